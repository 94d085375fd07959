// Which scenario files a `rig run DIR|FILE|SUITE...` means (docs/lab.md "Selecting
// scenarios"):
//   FILE.toml    that scenario
//   DIR          every *.toml and *.suite under it, recursively, in sorted order (entries of a
//                folder by name; hidden entries and symlinked folders are skipped)
//   FILE.suite   a list of scenario paths, one per line, relative to the suite's folder ('#'
//                starts a comment); each may be a scenario, a folder or another suite
// Each file appears once, where it is first reached (a folder holding both a scenario and a suite
// that lists it runs it once). Errors are rig::InputError naming the argument or the suite line.
#pragma once

#include <filesystem>
#include <vector>

namespace rig::core {

std::vector<std::filesystem::path> collect_scenario_files(const std::vector<std::filesystem::path>& args);

}  // namespace rig::core
