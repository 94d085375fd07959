// `rig scenario check FILE|DIR...`: validate scenario files without running them.
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include <fmt/core.h>

#include "rig/cli/command.hpp"
#include "rig/core/scenario.hpp"
#include "rig/core/scenario_set.hpp"
#include "rig/support/errors.hpp"

// Named per command so the commands compile as one unity source (rig/cli/CMakeLists.txt).
namespace rig_cmd_scenario {
namespace {

struct CheckOpts {
  std::vector<std::string> paths;
  std::string shared_dir;
};

const bool registered = rig::cli::register_command(
    {35, "scenario", "Scenario files: `scenario check FILE|DIR...` validates without running",
     [](CLI::App& sub) -> rig::cli::Runner {
       sub.require_subcommand(1);
       auto opts = std::make_shared<CheckOpts>();
       CLI::App* check = sub.add_subcommand("check", "Validate scenario files (exit 0 all valid, 2 any invalid)");
       check->add_option("paths", opts->paths, "Scenario files, suites (*.suite) or folders (recursively)")->required();
       check->add_option("--shared", opts->shared_dir, "Folder that $SHARED/ in replay paths means (default ../shared)");
       return [opts, check]() -> int {
         if (!check->parsed()) return rig::kExitError;
         std::vector<std::filesystem::path> args(opts->paths.begin(), opts->paths.end());
         int status = rig::kExitOk;
         for (const auto& file : rig::core::collect_scenario_files(args)) {
           try {
             auto s = rig::core::load_scenario(file, opts->shared_dir);
             fmt::print("ok      {}  ({}: {} criteria, sha256 {})\n", file.string(), s.name, s.acceptance.size(),
                        s.sha256.substr(0, 12));
             for (const auto& note : s.notes) fmt::print("  note: {}\n", note);
           } catch (const rig::InputError& e) {
             fmt::print(stderr, "invalid {}\n", e.what());
             status = rig::kExitError;
           }
         }
         return status;
       };
     }});

}  // namespace
}  // namespace rig_cmd_scenario
