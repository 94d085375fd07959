// `rig config`: the effective lab configuration and where each value came from (flag,
// environment, file:line, default). Precedence flag > environment > file > default
// (rig/core/lab_config.hpp).
#include <cstdio>
#include <memory>
#include <string>

#include <fmt/core.h>
#include <nlohmann/json.hpp>

#include "rig/cli/command.hpp"
#include "rig/core/lab_config.hpp"
#include "rig/support/errors.hpp"

// Named per command so the commands compile as one unity source (rig/cli/CMakeLists.txt).
namespace rig_cmd_config {
namespace {

struct ConfigOpts {
  rig::core::SettingFlags flags;
  bool json = false;
};

int show_config(const ConfigOpts& o) {
  const rig::core::LabConfig config = rig::core::load_lab_config();
  const rig::core::LabSettings s = rig::core::resolve_lab_settings(config, o.flags);
  auto value_or_dash = [](const std::string& v) { return v.empty() ? std::string("-") : v; };
  const std::string file = config.file ? config.file->string() : std::string();
  if (o.json) {
    auto entry = [](const std::string& value, const std::string& source) {
      return nlohmann::json{{"value", value.empty() ? nlohmann::json(nullptr) : nlohmann::json(value)}, {"source", source}};
    };
    nlohmann::json j;
    j["file"] = file.empty() ? nlohmann::json(nullptr) : nlohmann::json(file);
    j["file_located_by"] = config.located_by;
    j["database"] = entry(s.database.value, s.database.source);
    j["port"] = s.port ? entry(s.port->value, s.port->source) : entry("", "default (the scenario's: a spawned emulator)");
    j["port_name"] = s.port_name.empty() ? nlohmann::json(nullptr) : nlohmann::json(s.port_name);
    j["baud"] = s.baud ? nlohmann::json{{"value", *s.baud}, {"source", s.baud_source}}
                       : nlohmann::json{{"value", nullptr}, {"source", "default (the scenario's [link] baud, else 115200)"}};
    j["operator"] = entry(s.operator_name.value, s.operator_name.source);
    j["station"] = entry(s.station.value, s.station.source);
    j["dut"] = entry(s.dut.value, s.dut.source);
    j["ports"] = nlohmann::json::array();
    for (const auto& p : config.ports)
      j["ports"].push_back({{"name", p.name}, {"port", p.port}, {"baud", p.baud ? nlohmann::json(*p.baud) : nlohmann::json(nullptr)},
                            {"source", p.source}});
    fmt::print("{}\n", j.dump(2));
    return rig::kExitOk;
  }
  fmt::print("configuration file  {}\n", file.empty() ? fmt::format("none ({})", config.located_by)
                                                      : fmt::format("{} (found by {})", file, config.located_by));
  auto row = [](const char* key, const std::string& value, const std::string& source) {
    fmt::print("{:<10} {:<44} {}\n", key, value, source);
  };
  fmt::print("\n{:<10} {:<44} {}\n", "setting", "value", "from");
  row("database", s.database.value, s.database.source);
  if (s.port) row("port", s.port->value, s.port->source);
  else row("port", "(the scenario's: a spawned emulator)", "default");
  if (s.baud) row("baud", std::to_string(*s.baud), s.baud_source);
  else row("baud", "(the scenario's [link] baud, else 115200)", "default");
  row("operator", value_or_dash(s.operator_name.value), s.operator_name.source);
  row("station", value_or_dash(s.station.value), s.station.source);
  row("dut", value_or_dash(s.dut.value), s.dut.source);
  if (!config.ports.empty()) {
    fmt::print("\nnamed ports (--port NAME)\n");
    for (const auto& p : config.ports)
      fmt::print("  {:<12} {:<40} {}\n", p.name, p.port + (p.baud ? fmt::format(" at {} baud", *p.baud) : std::string()),
                 p.source);
  }
  fmt::print("\nprecedence: flag > environment (RIG_DB, RIG_PORT) > file > default\n");
  return rig::kExitOk;
}

const bool registered = rig::cli::register_command(
    {37, "config", "Show the effective lab configuration (rig.toml, RIG_DB, RIG_PORT) and where each value came from",
     [](CLI::App& sub) -> rig::cli::Runner {
       auto o = std::make_shared<ConfigOpts>();
       sub.add_option("--db", o->flags.db, "as for rig run: shows what it would use");
       sub.add_option("--port", o->flags.port, "as for rig run (a port, or a name from [ports])");
       sub.add_option("--operator", o->flags.operator_name, "as for rig run");
       sub.add_option("--station", o->flags.station, "as for rig run");
       sub.add_option("--dut", o->flags.dut, "as for rig run");
       sub.add_flag("--json", o->json, "print the settings as JSON: {\"database\": {\"value\", \"source\"}, ...}");
       return [o] { return show_config(*o); };
     }});

}  // namespace
}  // namespace rig_cmd_config
