// The stored runs the report tests render, built once per test run by `reports_fixture`
// (a CTest fixture, tests/reports/CMakeLists.txt) into RIG_REPORTS_FIXTURE_DIR:
//   results.sqlite   every shipped scenario run by the real `rig run` against the emulator
//                    (link-faults shortened to 5000 samples: its fault schedule costs seconds of
//                    retransmit timeouts per 10^4 samples; the report's figures are paper's), a
//                    failing run (paper against `vc33-emu --defect stale`), a dynamic-response
//                    run measured with the dynamics kernels on the C3x filter model, a run whose
//                    board stream fails its CRC-32, one missing its reference stream, and a run
//                    whose every string is markup;
//   console/NAME.txt what `rig run` printed for each (the console's duration);
//   trend.sqlite     30 nightly runs of two scenarios on 30 dates;
//   index.json       run ids by name.
#pragma once

#include <sys/wait.h>

#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <nlohmann/json.hpp>

namespace rig::reports::fixture {

inline std::filesystem::path dir() { return RIG_REPORTS_FIXTURE_DIR; }
inline std::filesystem::path results_db() { return dir() / "results.sqlite"; }
inline std::filesystem::path trend_db() { return dir() / "trend.sqlite"; }
inline std::filesystem::path index_file() { return dir() / "index.json"; }

inline std::string slurp(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// A shell command's exit status (-1 when it did not exit normally).
inline int shell(const std::string& cmd) {
  const int st = std::system(cmd.c_str());
  return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

inline nlohmann::json index() { return nlohmann::json::parse(slurp(index_file()), nullptr, false); }

// Names of the runs in results.sqlite, in index.json.
inline constexpr const char* kShipped[] = {"paper", "paper-exact", "rate-fidelity", "soak", "link-faults"};

}  // namespace rig::reports::fixture
