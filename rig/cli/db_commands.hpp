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

// Read-only: needs no write permission and never creates or changes a file (docs/database.md).
inline rig::db::ResultsDb open_existing(const std::string& path) {
  rig::db::OpenOptions o;
  o.create = false;
  o.read_only = true;
  return rig::db::ResultsDb::open(path, o);
}

// `--since YYYY-MM-DD[THH:MM[:SS[.fff]]][Z]` (UTC) for `rig runs` and `rig report --trend`: a real
// date and time (2026-13-45 is refused), returned in the form started_at compares with.
inline std::string parse_since(const std::string& text, const std::string& flag = "--since") {
  static const std::regex kDate(R"(([0-9]{4})-([0-9]{2})-([0-9]{2})(T([0-9]{2}):([0-9]{2})(:([0-9]{2})(\.[0-9]{1,9})?)?)?Z?)");
  std::smatch m;
  const auto bad = [&](const std::string& why) { throw rig::InputError(flag, std::nullopt, text, why); };
  if (!std::regex_match(text, m, kDate)) bad("expected YYYY-MM-DD or YYYY-MM-DDTHH:MM[:SS] (UTC)");
  const int year = std::stoi(m[1]), month = std::stoi(m[2]), day = std::stoi(m[3]);
  if (month < 1 || month > 12) bad(fmt::format("month {} is not 01 to 12", m[2].str()));
  static const int kDays[] = {31, 28, 31, 30, 31, 30, 31, 31, 30, 31, 30, 31};
  const bool leap = (year % 4 == 0 && year % 100 != 0) || year % 400 == 0;
  const int days = kDays[month - 1] + (month == 2 && leap ? 1 : 0);
  if (day < 1 || day > days) bad(fmt::format("day {} is not 01 to {} in {}-{}", m[3].str(), days, m[1].str(), m[2].str()));
  if (m[4].matched) {
    if (std::stoi(m[5]) > 23) bad(fmt::format("hour {} is not 00 to 23", m[5].str()));
    if (std::stoi(m[6]) > 59) bad(fmt::format("minute {} is not 00 to 59", m[6].str()));
    if (m[7].matched && std::stoi(m[8]) > 59) bad(fmt::format("second {} is not 00 to 59", m[8].str()));
  }
  std::string bound = text;
  if (!bound.empty() && bound.back() == 'Z') bound.pop_back();  // started_at ends in "Z" after the milliseconds
  return bound;
}

// `accepted` names what the command takes in the error ("a positive integer, or \"latest\"").
inline std::int64_t parse_run_id(const std::string& text, const std::string& accepted = "a positive integer") {
  static const std::regex kId("[0-9]{1,18}");
  if (!std::regex_match(text, kId)) throw rig::InputError("RUN", std::nullopt, text, "not a run id (" + accepted + ")");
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
