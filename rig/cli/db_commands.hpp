// Helpers of the commands that read the results database (`rig runs`, `rig show`, `rig export`):
// they never create it.
#pragma once

#include <cmath>
#include <cstdint>
#include <regex>
#include <string>

#include <fmt/core.h>

#include "rig/db/results_db.hpp"
#include "rig/db/run_json.hpp"
#include "rig/support/errors.hpp"

namespace rig::cli {

inline rig::db::ResultsDb open_existing(const std::string& path) {
  rig::db::OpenOptions o;
  o.create = false;
  return rig::db::ResultsDb::open(path, o);
}

inline std::int64_t parse_run_id(const std::string& text) {
  static const std::regex kId("[0-9]{1,18}");
  if (!std::regex_match(text, kId)) throw rig::InputError("RUN", std::nullopt, text, "not a run id (a positive integer)");
  return std::stoll(text);
}

inline rig::db::RunRecord require_run(rig::db::ResultsDb& db, std::int64_t id) {
  auto run = db.get_run(id);
  if (!run) throw rig::InputError(db.path(), std::nullopt, fmt::format("run {}", id), "no such run");
  return *run;
}

inline std::string board_text(const rig::db::RunRecord& r) {
  if (!r.board) return "-";
  return fmt::format("{} fw {} {}", rig::db::board_id_string(r.board->board_id), rig::db::fw_version_string(r.board->fw_version),
                     r.board->float_format);
}

inline std::string value_text(double v) { return std::isfinite(v) ? fmt::format("{:.6g}", v) : std::string("-"); }


}  // namespace rig::cli
