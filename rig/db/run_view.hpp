// A plain, self-contained view of stored runs for the reports (reports/ renders these and
// nothing else: no SQL, no scenario parsing, no statistics of its own). Built here, beside the
// database, from one read of a run: its record, the scenario's stored text and the few facts the
// report needs from it, the criteria rows, the metrics with their JSON detail, the decoded
// streams with their integrity, and the identity block. docs/reports.md.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "rig/db/results_db.hpp"

namespace rig::db {

// A stored stream as the report needs it. `missing`: no such stream stored; `corrupt`: stored,
// but it fails its CRC-32 or cannot be decoded (`problem` says which, as rig export would).
enum class StreamState { ok, missing, corrupt };
struct StreamView {
  StreamKind kind = StreamKind::kRaw;
  StreamState state = StreamState::missing;
  std::string problem;
  double rate_hz = 0.0;
  std::vector<double> values;  // decoded samples (C3x words as their exact values); empty unless ok
};

struct ScenarioView {
  std::string name;
  std::string file_path;
  std::string sha256;
  std::string content;          // the exact text the run used; empty when not stored
  // Facts read from that text (it was validated when the run started): its `purpose` line and
  // what it reproduces (`reproduces = "paper-table2"`: the report sets Table 2 beside the figures).
  std::string purpose;
  std::string reproduces;
};

// Who tested what, with what. Every field is text; empty means the run did not store it (the
// report prints a dash). DUT serial and station: filled once the database stores them.
struct IdentityView {
  std::string dut_serial;
  std::string station;
  std::string operator_name;
  std::string host;
  std::string board_id;         // board_id_string(): "0x33"
  std::string firmware;         // "1.2"
  std::string float_format;     // "c3x", "ieee32", "double"
  std::string rig_version;
  std::string scenario_sha256;
  std::string port;
};

struct RunView {
  RunRecord run;
  ScenarioView scenario;
  IdentityView identity;
  std::vector<CriterionRecord> criteria;  // in the order the run judged them
  std::vector<Metric> metrics;
  std::array<StreamView, 3> streams;      // raw, board, reference
  // Why the stored run is incomplete for a report: a stream that fails its checksum, or one a
  // finished (passed or failed) run must have and does not. Empty: nothing is damaged.
  std::vector<std::string> integrity_problems;
  std::string database_path;

  const Metric* metric(std::string_view name) const;  // nullptr when not stored
  const StreamView& stream(StreamKind kind) const;
  bool damaged() const { return !integrity_problems.empty(); }
};

// Throws std::invalid_argument when the run does not exist.
RunView build_run_view(ResultsDb& db, std::int64_t run_id);

struct TrendRun {
  RunRecord run;
  std::vector<CriterionRecord> criteria;
};
struct TrendView {
  std::string database_path;
  RunFilter filter;
  std::vector<TrendRun> runs;   // oldest first (started_at, then id)
};
TrendView build_trend_view(ResultsDb& db, const RunFilter& filter);

// The scenario facts above, from a scenario's text; unreadable text gives empty facts.
void read_scenario_facts(const std::string& content, ScenarioView& out);

// The marginal band of a criterion as text in its unit's numbers, e.g. "[10, 11)" for ">= 10"
// with a 10 % band, "(4.5e-05, 5e-05]" for "<= 5e-05", "[0.9, 0.92) and (1.08, 1.1]" for
// "within [0.9, 1.1]"; empty when it has none.
std::string marginal_band_text(const CriterionRecord& c);

}  // namespace rig::db
