// Strict loader of rig.toml and the precedence flag > environment > file > default.
#include "rig/core/lab_config.hpp"

#include <cctype>
#include <cstdlib>
#include <fstream>
#include <set>
#include <sstream>

#include <fmt/format.h>
#include <toml++/toml.h>

#include "drivers/open_transport.hpp"
#include "rig/core/run_sinks.hpp"
#include "rig/core/toml_names.hpp"
#include "rig/db/results_db.hpp"
#include "rig/support/errors.hpp"
#include "rig/support/text.hpp"

namespace rig::core {
namespace {

namespace fs = std::filesystem;

std::string env(const char* name) {
  const char* v = std::getenv(name);
  return v ? v : "";
}

std::string where(const fs::path& file, const toml::node& n) { return fmt::format("{}:{}", file.string(), line_of(n)); }

[[noreturn]] void refuse(const fs::path& file, const toml::node& n, const std::string& key, const std::string& why) {
  throw InputError(file.string(), line_of(n), key, why);
}

std::string string_value(const fs::path& file, const toml::node& n, const std::string& key) {
  if (!n.is_string()) refuse(file, n, key, fmt::format("expected a string, got {}", toml_type_name(n)));
  const std::string v = n.as_string()->get();
  if (v.empty()) refuse(file, n, key, "must not be empty");
  return v;
}

// The board's CPU clock as the bench knows it (its crystal): Hz, > 0 and at most 1 THz.
double clock_value(const fs::path& file, const toml::node& n, const std::string& key) {
  if (!n.is_integer() && !n.is_floating_point()) refuse(file, n, key, fmt::format("expected a number of Hz, got {}", toml_type_name(n)));
  const double v = n.is_integer() ? static_cast<double>(n.as_integer()->get()) : n.as_floating_point()->get();
  if (!(v > 0) || v > 1e12) refuse(file, n, key, fmt::format("must be a clock in Hz, > 0 and <= 1e12, got {}", v));
  return v;
}

unsigned baud_value(const fs::path& file, const toml::node& n, const std::string& key) {
  if (!n.is_integer()) refuse(file, n, key, fmt::format("expected an integer, got {}", toml_type_name(n)));
  const std::int64_t v = n.as_integer()->get();
  if (v < 50 || v > 12000000) refuse(file, n, key, fmt::format("must be a baud rate in 50..12000000, got {}", v));
  return static_cast<unsigned>(v);
}

bool is_port_name(const std::string& s) {
  if (s.empty() || s.size() > 64) return false;
  for (char c : s)
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_' || c == '.')) return false;
  return true;
}

// A port string the drivers understand, rather than a name for one.
bool looks_like_port(const std::string& s) {
  return s.find(':') != std::string::npos || s.find('/') != std::string::npos || s == "emulator" ||
         s.rfind("COM", 0) == 0;
}

}  // namespace

const NamedPort* LabConfig::find_port(const std::string& name) const {
  for (const auto& p : ports)
    if (p.name == name) return &p;
  return nullptr;
}

fs::path lab_config_path(std::string* located_by) {
  auto say = [&](const char* how) {
    if (located_by) *located_by = how;
  };
  if (const std::string explicit_path = env("RIG_CONFIG"); !explicit_path.empty()) {
    say("RIG_CONFIG");
    return explicit_path;
  }
  if (const std::string xdg = env("XDG_CONFIG_HOME"); !xdg.empty() && fs::path(xdg).is_absolute()) {
    say("$XDG_CONFIG_HOME");
    return fs::path(xdg) / "rig" / "rig.toml";
  }
  if (const std::string home = env("HOME"); !home.empty()) {
    say("~/.config");
    return fs::path(home) / ".config" / "rig" / "rig.toml";
  }
  say("none (no HOME)");
  return {};
}

LabConfig parse_lab_config(const std::string& text, const fs::path& file) {
  toml::table root;
  try {
    root = toml::parse(text, file.string());
  } catch (const toml::parse_error& e) {
    throw InputError(file.string(), e.source().begin.line, "", std::string("TOML syntax: ") + std::string(e.description()));
  }
  LabConfig c;
  c.file = file;
  static const std::set<std::string> kTop = {"database", "port", "baud", "board_clock_hz", "operator", "station", "ports"};
  for (const auto& [k, node] : root) {
    const std::string key(k.str());
    if (!kTop.count(key))
      refuse(file, node, key, "unknown key (expected database, port, baud, board_clock_hz, operator, station or [ports.NAME])");
    if (key == "ports") {
      if (!node.is_table()) refuse(file, node, key, fmt::format("expected a table of named ports, got {}", toml_type_name(node)));
      for (const auto& [pk, pnode] : *node.as_table()) {
        const std::string name(pk.str());
        const std::string qualified = "ports." + name;
        if (!pnode.is_table()) refuse(file, pnode, qualified, fmt::format("expected a table, got {}", toml_type_name(pnode)));
        if (!is_port_name(name) || looks_like_port(name))
          refuse(file, pnode, qualified, "a port name is letters, digits, '-', '_' and '.' (and no port string itself)");
        NamedPort np;
        np.name = name;
        np.source = where(file, pnode);
        bool has_port = false;
        for (const auto& [fk, fnode] : *pnode.as_table()) {
          const std::string field(fk.str());
          if (field == "port") {
            np.port = string_value(file, fnode, qualified + ".port");
            has_port = true;
          } else if (field == "baud") {
            np.baud = baud_value(file, fnode, qualified + ".baud");
          } else if (field == "board_clock_hz") {
            np.board_clock_hz = clock_value(file, fnode, qualified + ".board_clock_hz");
          } else {
            refuse(file, fnode, qualified + "." + field, "unknown key (expected port, baud or board_clock_hz)");
          }
        }
        if (!has_port) refuse(file, pnode, qualified + ".port", "missing: the port this name stands for");
        if (!looks_like_port(np.port))
          refuse(file, pnode, qualified + ".port", fmt::format("'{}' is no port (expected {})", np.port, drivers::port_forms_list()));
        c.ports.push_back(std::move(np));
      }
    } else if (key == "baud") {
      c.baud = baud_value(file, node, key);
      c.baud_source = where(file, node);
    } else if (key == "board_clock_hz") {
      c.board_clock_hz = clock_value(file, node, key);
      c.board_clock_source = where(file, node);
    } else {
      Sourced v{string_value(file, node, key), where(file, node)};
      if (key == "database") c.database = v;
      if (key == "port") c.port = v;
      if (key == "operator") c.operator_name = v;
      if (key == "station") c.station = v;
    }
  }
  return c;
}

LabConfig load_lab_config() {
  std::string how;
  const fs::path path = lab_config_path(&how);
  LabConfig none;
  none.located_by = path.empty() ? how : fmt::format("none at {} ({})", path.string(), how);
  if (path.empty()) return none;
  std::error_code ec;
  if (!fs::exists(path, ec)) {
    if (how == "RIG_CONFIG") throw InputError(path.string(), "RIG_CONFIG names no such file");
    return none;
  }
  std::ifstream f(path, std::ios::binary);
  if (!f) throw InputError(path.string(), "cannot read the configuration file");
  std::stringstream ss;
  ss << f.rdbuf();
  LabConfig c = parse_lab_config(ss.str(), path);
  c.located_by = how;
  return c;
}

void check_identity_text(const std::string& what, const Sourced& v, bool allow_spaces) {
  if (v.value.empty()) return;
  auto bad = [&](const std::string& why) { throw InputError(v.source, std::nullopt, what, why); };
  if (v.value.size() > 64) bad(fmt::format("at most 64 characters, got {}", v.value.size()));
  for (std::size_t i = 0; i < v.value.size(); ++i) {
    const auto c = static_cast<unsigned char>(v.value[i]);
    if (c < 0x20 || c == 0x7F) bad("control characters are not allowed");
    if (!allow_spaces && (c == ' ' || c >= 0x80))
      bad(fmt::format("'{}' has a space or a non-ASCII character (a serial number or station name is printable ASCII "
                      "without spaces)",
                      v.value));
  }
  // UTF-8 (operator names may hold any letter; JSON, XML and the database need valid text). A
  // flag's message names the flag alone, a file's names the file, line and key.
  rig::require_utf8(v.value, v.source, v.source.rfind("--", 0) == 0 ? std::string() : what);
}

LabSettings resolve_lab_settings(const LabConfig& config, const SettingFlags& flags) {
  LabSettings s;
  // database
  if (!flags.db.empty()) s.database = {flags.db, "--db"};
  else if (const std::string e = env("RIG_DB"); !e.empty()) s.database = {e, "RIG_DB"};
  else if (config.database) s.database = *config.database;
  else s.database = {rig::db::kDefaultDbPath, "default"};
  // port
  if (!flags.port.empty()) s.port = Sourced{flags.port, "--port"};
  else if (const std::string e = env("RIG_PORT"); !e.empty()) s.port = Sourced{e, "RIG_PORT"};
  else if (config.port) s.port = *config.port;
  if (s.port && !looks_like_port(s.port->value)) {
    const NamedPort* named = config.find_port(s.port->value);
    if (!named) {
      std::string names;
      for (const auto& p : config.ports) names += (names.empty() ? "" : ", ") + p.name;
      throw InputError(s.port->source, std::nullopt, s.port->value,
                       config.file ? fmt::format("no port of that name in {} (named ports: {})", config.file->string(),
                                                 names.empty() ? "none" : names)
                                   : fmt::format("no such port, and no configuration file names it (expected {}, or a "
                                                 "[ports.NAME] of rig.toml)",
                                                 drivers::port_forms_list()));
    }
    s.port_name = named->name;
    s.port = Sourced{named->port, fmt::format("{} via {} [ports.{}]", s.port->source, named->source, named->name)};
    if (named->baud) {
      s.baud = named->baud;
      s.baud_source = named->source + " [ports." + named->name + "]";
    }
    if (named->board_clock_hz) {
      s.board_clock_hz = named->board_clock_hz;
      s.board_clock_source = named->source + " [ports." + named->name + "]";
    }
  }
  if (!s.board_clock_hz && config.board_clock_hz) {
    s.board_clock_hz = config.board_clock_hz;
    s.board_clock_source = config.board_clock_source;
  }
  if (!s.baud && config.baud) {
    s.baud = config.baud;
    s.baud_source = config.baud_source;
  }
  // identity
  if (!flags.operator_name.empty()) s.operator_name = {flags.operator_name, "--operator"};
  else if (config.operator_name) s.operator_name = *config.operator_name;
  else {
    auto [name, source] = default_operator();
    s.operator_name = {name, source.empty() ? "none" : source};
  }
  if (!flags.station.empty()) s.station = {flags.station, "--station"};
  else if (config.station) s.station = *config.station;
  else s.station = {"", "none"};
  s.dut = flags.dut.empty() ? Sourced{"", "none"} : Sourced{flags.dut, "--dut"};
  check_identity_text("operator", s.operator_name, true);
  check_identity_text("station", s.station, false);
  check_identity_text("dut", s.dut, false);
  return s;
}

Sourced resolve_database(const std::string& flag) {
  if (!flag.empty()) return {flag, "--db"};
  if (const std::string e = env("RIG_DB"); !e.empty()) return {e, "RIG_DB"};
  const LabConfig c = load_lab_config();
  if (c.database) return *c.database;
  return {rig::db::kDefaultDbPath, "default"};
}

}  // namespace rig::core
