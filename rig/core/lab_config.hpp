// The lab configuration: what a bench would otherwise retype on every command (docs/lab.md).
//
//   file     $RIG_CONFIG, else $XDG_CONFIG_HOME/rig/rig.toml, else ~/.config/rig/rig.toml
//            (missing: no configuration; $RIG_CONFIG naming a missing file is an error)
//   keys     database = "/srv/rig/results.sqlite"   default --db
//            port     = "bench3"                    default --port (a name below, or a port)
//            baud     = 115200                      the line's baud for serial and rfc2217 ports
//            board_clock_hz = 150e6                 the board's CPU clock as the bench knows it: HELLO's
//                                                   must agree, and the CPU budget is computed from it
//            operator = "alice"                     default --operator
//            station  = "lab-a/bench-3"             default --station
//            [ports.bench3]                         a named port: --port bench3
//            port = "rfc2217://lab-host-3:3001"     ... resolves to this
//            baud = 115200                          ... with this baud
//            board_clock_hz = 150e6                 ... the board on it has this clock
//   env      RIG_DB (database), RIG_PORT (port)
//
// Precedence: flag > environment > file > default. Loading is strict: an unknown key or a value
// of the wrong type is an InputError naming file:line: key. Every resolved value says where it
// came from ("--db", "RIG_DB", "/home/a/.config/rig/rig.toml:3", "default").
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace rig::core {

struct Sourced {
  std::string value;
  std::string source;  // "--port", "RIG_PORT", "FILE:LINE", "default", "$USER", ...
};

struct NamedPort {
  std::string name;
  std::string port;               // what it resolves to
  std::optional<unsigned> baud;
  std::optional<double> board_clock_hz;
  std::string source;             // FILE:LINE of its table
};

struct LabConfig {
  std::optional<std::filesystem::path> file;  // the file read; none when there is none
  std::string located_by;                     // "RIG_CONFIG", "$XDG_CONFIG_HOME", "~/.config"; or where it looked
  std::optional<Sourced> database, port, operator_name, station;
  std::optional<unsigned> baud;
  std::string baud_source;
  std::optional<double> board_clock_hz;
  std::string board_clock_source;
  std::vector<NamedPort> ports;               // in the file's order
  const NamedPort* find_port(const std::string& name) const;
};

// The configuration file's path by the rules above, and how it was found (for `rig config`).
std::filesystem::path lab_config_path(std::string* located_by = nullptr);
// Reads the file at lab_config_path() if there is one. Throws rig::InputError.
LabConfig load_lab_config();
LabConfig parse_lab_config(const std::string& text, const std::filesystem::path& file);

// The command line's share of the settings (empty: not given).
struct SettingFlags {
  std::string db, port, operator_name, station, dut;
};

// Everything a command needs, resolved flag > environment > file > default.
struct LabSettings {
  Sourced database;                 // default "rig-results.sqlite"
  std::optional<Sourced> port;      // none: the scenario's (normally a spawned emulator)
  std::string port_name;            // the [ports] name it resolved from, if any
  std::optional<unsigned> baud;     // named port's, else the file's
  std::string baud_source;
  std::optional<double> board_clock_hz;  // named port's, else the file's
  std::string board_clock_source;
  Sourced operator_name;            // default $USER, else the account's name
  Sourced station;                  // empty when none
  Sourced dut;                      // --dut only; empty when none
};
// Throws rig::InputError for a --port/RIG_PORT/port that is neither a port nor a configured name,
// and for identity fields that are not printable text of 1..64 characters (dut and station: no
// whitespace either).
LabSettings resolve_lab_settings(const LabConfig& config, const SettingFlags& flags);

// Only the database (commands that read it: runs, show, export, report): flag > RIG_DB > file >
// default. Loads the configuration itself.
Sourced resolve_database(const std::string& flag);

// Checks one identity field; throws rig::InputError naming `source`.
void check_identity_text(const std::string& what, const Sourced& value, bool allow_spaces);

}  // namespace rig::core
