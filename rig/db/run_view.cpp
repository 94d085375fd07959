#include "rig/db/run_view.hpp"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>
#include <sqlite3.h>
#include <toml++/toml.h>

#include "rig/db/run_json.hpp"

namespace rig::db {

namespace {

// The scenario row of a run (RunRecord carries only its name and hash).
void read_scenario_row(ResultsDb& db, std::int64_t run_id, ScenarioView& out) {
  sqlite3_stmt* st = nullptr;
  const char* sql =
      "SELECT s.name, s.file_path, s.sha256, s.content FROM runs r JOIN scenarios s ON s.id = r.scenario_id "
      "WHERE r.id = ?";
  if (sqlite3_prepare_v2(db.handle(), sql, -1, &st, nullptr) != SQLITE_OK) {
    const std::string why = sqlite3_errmsg(db.handle());
    sqlite3_finalize(st);
    throw DbError(fmt::format("results database {}: read the scenario of run {}: {}", db.path(), run_id, why));
  }
  sqlite3_bind_int64(st, 1, run_id);
  const int rc = sqlite3_step(st);
  if (rc == SQLITE_ROW) {
    auto col = [&](int i) {
      const unsigned char* t = sqlite3_column_text(st, i);
      return t ? std::string(reinterpret_cast<const char*>(t), static_cast<std::size_t>(sqlite3_column_bytes(st, i)))
               : std::string();
    };
    out.name = col(0);
    out.file_path = col(1);
    out.sha256 = col(2);
    out.content = col(3);
  }
  const std::string why = rc == SQLITE_ROW || rc == SQLITE_DONE ? std::string() : sqlite3_errmsg(db.handle());
  sqlite3_finalize(st);
  if (!why.empty()) throw DbError(fmt::format("results database {}: read the scenario of run {}: {}", db.path(), run_id, why));
}

StreamView read_stream(ResultsDb& db, std::int64_t run_id, StreamKind kind, const std::vector<StreamInfo>& stored) {
  StreamView v;
  v.kind = kind;
  const auto info = std::find_if(stored.begin(), stored.end(), [&](const StreamInfo& s) { return s.kind == kind; });
  if (info == stored.end()) {
    v.problem = fmt::format("no '{}' stream is stored for run {}", to_string(kind), run_id);
    return v;
  }
  v.rate_hz = info->rate_hz;
  try {
    v.values = db.get_stream(run_id, kind);
    v.state = StreamState::ok;
  } catch (const DbError& e) {
    v.state = StreamState::corrupt;
    v.problem = e.what();
  }
  return v;
}

std::string band_number(double v) { return fmt::format("{:g}", v); }

}  // namespace

const Metric* RunView::metric(std::string_view name) const {
  for (const auto& m : metrics)
    if (m.name == name) return &m;
  return nullptr;
}

const StreamView& RunView::stream(StreamKind kind) const {
  for (const auto& s : streams)
    if (s.kind == kind) return s;
  return streams[0];
}

void read_scenario_facts(const std::string& content, ScenarioView& out) {
  if (content.empty()) return;
  try {
    const toml::table root = toml::parse(content);
    out.purpose = root["purpose"].value_or(std::string());
    out.reproduces = root["reproduces"].value_or(std::string());
  } catch (const toml::parse_error&) {
    // A text the loader accepted parses; anything else simply has no facts.
  }
}

RunView build_run_view(ResultsDb& db, std::int64_t run_id) {
  auto run = db.get_run(run_id);
  if (!run) throw std::invalid_argument(fmt::format("{}: run {}: no such run", db.path(), run_id));
  RunView v;
  v.run = std::move(*run);
  v.database_path = db.path();
  read_scenario_row(db, run_id, v.scenario);
  if (v.scenario.name.empty()) v.scenario.name = v.run.scenario;
  if (v.scenario.sha256.empty()) v.scenario.sha256 = v.run.scenario_sha256;
  read_scenario_facts(v.scenario.content, v.scenario);
  v.criteria = db.get_criteria(run_id);
  v.metrics = db.get_metrics(run_id);

  const auto stored = db.list_streams(run_id);
  const StreamKind kinds[] = {StreamKind::kRaw, StreamKind::kBoard, StreamKind::kReference};
  // A finished run stored all three streams in the transaction that finished it; an aborted run
  // may have stopped before any sample moved.
  const bool finished = v.run.status == RunStatus::kPassed || v.run.status == RunStatus::kFailed;
  for (std::size_t i = 0; i < 3; ++i) {
    v.streams[i] = read_stream(db, run_id, kinds[i], stored);
    if (v.streams[i].state == StreamState::corrupt)
      v.integrity_problems.push_back(fmt::format("the stored '{}' stream is damaged: {}", to_string(kinds[i]),
                                                 v.streams[i].problem));
    else if (v.streams[i].state == StreamState::missing && finished)
      v.integrity_problems.push_back(fmt::format("the '{}' stream of this {} run is missing from the database",
                                                 to_string(kinds[i]), to_string(v.run.status)));
  }

  IdentityView& id = v.identity;
  id.operator_name = v.run.operator_name;
  id.host = v.run.host;
  id.rig_version = v.run.rig_version;
  id.scenario_sha256 = v.scenario.sha256;
  id.port = v.run.port;
  if (v.run.board) {
    id.board_id = board_id_string(v.run.board->board_id);
    id.firmware = fw_version_string(v.run.board->fw_version);
    id.float_format = v.run.board->float_format;
  }
  // DUT serial and station: not stored by this schema; they stay empty (a dash on the page).
  return v;
}

TrendView build_trend_view(ResultsDb& db, const RunFilter& filter) {
  TrendView t;
  t.database_path = db.path();
  t.filter = filter;
  for (auto& r : db.list_runs(filter)) {
    TrendRun tr;
    tr.criteria = db.get_criteria(r.id);
    tr.run = std::move(r);
    t.runs.push_back(std::move(tr));
  }
  std::stable_sort(t.runs.begin(), t.runs.end(), [](const TrendRun& a, const TrendRun& b) {
    return a.run.started_at != b.run.started_at ? a.run.started_at < b.run.started_at : a.run.id < b.run.id;
  });
  return t;
}

std::string marginal_band_text(const CriterionRecord& c) {
  const double f = c.marginal_band;
  if (!(f > 0) || !std::isfinite(f)) return {};
  if (c.comparison == ">=" && c.lower)
    return fmt::format("[{}, {})", band_number(*c.lower), band_number(*c.lower + f * std::abs(*c.lower)));
  if (c.comparison == "<=" && c.upper)
    return fmt::format("({}, {}]", band_number(*c.upper - f * std::abs(*c.upper)), band_number(*c.upper));
  if (c.comparison == "within" && c.lower && c.upper) {
    const double w = f * (*c.upper - *c.lower);
    return fmt::format("[{}, {}) and ({}, {}]", band_number(*c.lower), band_number(*c.lower + w),
                       band_number(*c.upper - w), band_number(*c.upper));
  }
  return {};
}

}  // namespace rig::db
