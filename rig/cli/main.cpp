// `rig`: the harness's command line. Commands live in cmd_*.cpp and register themselves.
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <memory>
#include <vector>

#include <CLI/CLI.hpp>
#include <fmt/core.h>

#include "drivers/log.hpp"
#include "rig/cli/command.hpp"
#include "rig/db/results_db.hpp"
#include "rig/support/errors.hpp"

#ifndef RIG_VERSION_STRING
#define RIG_VERSION_STRING "unknown"
#endif

namespace rig::cli {
namespace {
std::vector<CommandSpec>& registry() {
  static std::vector<CommandSpec> specs;
  return specs;
}
}  // namespace

bool register_command(CommandSpec spec) {
  registry().push_back(std::move(spec));
  return true;
}
}  // namespace rig::cli

int main(int argc, char** argv) {
  using namespace rig::cli;
  CLI::App app{"rig - hardware-in-the-loop test rig for Kalman-filtered MEMS gyro drift on TMS320VC33 boards"};
  app.set_version_flag("--version", std::string(RIG_VERSION_STRING));
  app.require_subcommand(1);
  std::string log_level;
  app.add_option("--log-level", log_level,
                 "stderr log level, before the command: trace (every frame on the board link), debug (retransmit "
                 "timeouts, NAKs), info (run events), warn, error, critical, off. Default: $RIG_LOG_LEVEL, else "
                 "trace if RIG_LINK_TRACE=1, else warn")
      ->check(CLI::IsMember({"trace", "debug", "info", "warn", "error", "critical", "off"}));
  app.footer(std::string("Lab configuration: rig.toml ($RIG_CONFIG, else $XDG_CONFIG_HOME/rig/rig.toml, else "
                         "~/.config/rig/rig.toml), $RIG_DB, $RIG_PORT; `rig config` shows what applies.\n") +
             rig::kExitCodesHelp);

  auto specs = registry();
  std::stable_sort(specs.begin(), specs.end(),
                   [](const CommandSpec& a, const CommandSpec& b) { return a.order < b.order; });
  std::vector<std::pair<CLI::App*, Runner>> commands;
  for (auto& spec : specs) {
    CLI::App* sub = app.add_subcommand(spec.name, spec.description);
    sub->footer(rig::kExitCodesHelp);  // a command may put its own (which says them too)
    commands.emplace_back(sub, spec.attach(*sub));
  }

  try {
    app.parse(argc, argv);
  } catch (const CLI::Success& e) {
    return app.exit(e);  // --help, --version
  } catch (const CLI::ParseError& e) {
    app.exit(e);
    return rig::kExitError;
  }
  // The environment's default applies when --log-level is not given; a bad value is a usage error.
  auto level = log_level.empty() ? drivers::logging::level_from_environment(std::getenv("RIG_LOG_LEVEL"),
                                                                            std::getenv("RIG_LINK_TRACE"))
                                 : drivers::logging::parse_level(log_level).value();
  if (!level) {
    fmt::print(stderr, "rig: error: {}\n", level.error().message);
    return rig::kExitError;
  }
  drivers::logging::set_level(*level);

  try {
    for (auto& [sub, run] : commands)
      if (sub->parsed()) return run();
  } catch (const rig::InputError& e) {
    fmt::print(stderr, "rig: error: {}\n", e.what());
    return rig::kExitError;
  } catch (const rig::InfrastructureError& e) {
    fmt::print(stderr, "rig: error: {}\n", e.what());
    return rig::kExitInfrastructure;
  } catch (const rig::db::DbError& e) {
    fmt::print(stderr, "rig: error: {}\n", e.what());
    return e.is_infrastructure() ? rig::kExitInfrastructure : rig::kExitError;
  } catch (const std::exception& e) {
    fmt::print(stderr, "rig: error: {}\n", e.what());
    return rig::kExitError;
  }
  return rig::kExitError;
}
