// The results database: one SQLite file (WAL mode) shared by every `rig` process on a host.
// Schema, units, the run lifecycle and the stream encoding are documented in docs/database.md.
//
// Lifecycle of a run (each step its own short transaction, so a crash at any point leaves a
// consistent file):
//   begin_run        inserts the run as 'running' with the writer's pid and host;
//   add_metric/add_stream  optional intermediate data;
//   finish_run       the last metrics/streams, the criteria AND the final status in ONE transaction,
//                    so a run is never 'passed' with data missing;
//   abort_run        status 'aborted' with a reason.
// At open, runs left 'running' by a dead writer on this host become 'aborted' (see recover()).
//
// Thread-safety: one ResultsDb per thread (it owns one sqlite3 connection); any number of
// processes may open the same file at once. Not fork-safe: open a new one in the child.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <stdexcept>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

struct sqlite3;

namespace rig::db {

// A database failure; the message names the file and the SQL step. sqlite_code() is SQLite's
// primary result code when SQLite reported it (0 otherwise).
class DbError : public std::runtime_error {
 public:
  explicit DbError(const std::string& message, int sqlite_code = 0)
      : std::runtime_error(message), sqlite_code_(sqlite_code) {}
  int sqlite_code() const noexcept { return sqlite_code_; }
  // The database did not work (busy past the timeouts, locked, read-only, disk full, I/O error),
  // rather than being no usable database: an infrastructure failure (exit 3), not bad input.
  bool is_infrastructure() const noexcept;

 private:
  int sqlite_code_;
};

inline constexpr const char* kDefaultDbPath = "rig-results.sqlite";
inline constexpr int kBusyTimeoutMs = 10000;
inline constexpr int kStreamCompressionLevel = 1;  // zlib level of stream payloads, Huffman only (docs/database.md)
// Runs of other hosts still 'running' after this long are aborted as stale at open.
inline constexpr std::int64_t kStaleRunningHours = 72;

enum class RunStatus { kRunning, kPassed, kFailed, kAborted };
std::string to_string(RunStatus s);
RunStatus run_status_from_string(const std::string& s);  // throws DbError

enum class StreamKind { kRaw, kBoard, kReference };
std::string to_string(StreamKind k);
StreamKind stream_kind_from_string(const std::string& s);  // throws std::invalid_argument

// How samples are stored (before zlib): little-endian float64, float32, or TMS320C3x single-
// precision words (u32).
enum class StreamEncoding { kF64, kF32, kC3x32 };
std::string to_string(StreamEncoding e);  // "f64le", "f32le", "c3x32le"

// Exact value of a TMS320C3x single-precision word (SPRU031 ch. 5): the storage definition of
// kC3x32 streams.
double c3x_word_to_double(std::uint32_t word) noexcept;

struct BoardInfo {
  std::uint32_t board_id = 0;      // as reported in HELLO
  std::uint32_t fw_version = 0;    // major << 16 | minor
  std::string float_format;        // "c3x", "ieee32", "double"
};

struct RunInfo {
  std::optional<std::int64_t> scenario_ref;  // from upsert_scenario
  std::optional<std::int64_t> board_ref;     // from upsert_board
  std::string operator_name;
  std::string rig_version;
  std::string port;
  std::optional<std::int64_t> seed;
  // Who and what was tested (schema 4): the unit under test's serial number as the operator
  // gave it, the test station, and where the operator's name came from ("--operator",
  // "rig.toml:3", "$USER", ...). Empty when not given.
  std::string dut;
  std::string station;
  std::string operator_source;
};

// A measured value (one per name and run; writing a name again replaces it). Whether it passed
// is not here: that is a criterion's (below), so a metric limited twice keeps both verdicts.
struct Metric {
  std::string name;
  double value = 0.0;                  // NaN is stored as NULL and read back as NaN
  std::string unit;                    // e.g. "deg/s", "(deg/s)^2", "1" (dimensionless)
  std::string group;                   // conformance, noise, dynamics, health, link, model
  nlohmann::json detail;               // e.g. {"ci": [lo, hi]}; null for none
};

// One criterion of a run: (metric, comparison, limits) with the value it judged and the verdict.
// Rows of their own (table `criteria`), any number per metric.
struct CriterionRecord {
  std::string metric;
  std::string group;
  std::string comparison;              // ">=", "<=", "within", "=="; schema-2 rows may also hold "<", ">"
  std::optional<double> lower;         // ">=", "within", "==" (the value)
  std::optional<double> upper;         // "<=", "within", "==" (the value)
  double value = 0.0;                  // NaN (not measured) is stored as NULL
  std::string unit;
  bool pass = false;
  bool marginal = false;               // passed within the metric's marginal band (docs/metrics.md)
  std::string keys;                    // the scenario keys that stated it, ", "-separated
  // "run": judged by the run. Migrated from schema 2: "schema-2" (its metrics row), or
  // "schema-2-reason" (a failure schema 2 overwrote, recovered from the run's reason).
  std::string origin = "run";
  // The metric's marginal band as a fraction (of the limit for >= and <=, of the band's width for
  // `within`; docs/metrics.md); 0: none, and for rows stored before schema 4.
  double marginal_band = 0.0;

  std::string limit_text() const;      // ">= 10", "<= 5e-05", "within [0.9, 1.1]", "== 0"
  std::string verdict() const;         // "pass", "marginal", "fail"
};
// The limit text of a comparison and its limits (also for criteria not yet stored).
std::string format_limits(const std::string& comparison, std::optional<double> lower, std::optional<double> upper);

struct Stream {
  StreamKind kind = StreamKind::kRaw;
  StreamEncoding encoding = StreamEncoding::kF64;
  double rate_hz = 0.0;
  std::vector<double> values;          // kF64 / kF32 (kF32 rounds to float on store)
  std::vector<std::uint32_t> words;    // kC3x32
  std::size_t sample_count() const { return encoding == StreamEncoding::kC3x32 ? words.size() : values.size(); }

  static Stream from_doubles(StreamKind kind, double rate_hz, std::span<const double> v,
                             StreamEncoding enc = StreamEncoding::kF64);
  static Stream from_c3x_words(StreamKind kind, double rate_hz, std::span<const std::uint32_t> w);
};

struct RunRecord {
  std::int64_t id = 0;
  std::string scenario;                // name, empty when none
  std::string scenario_sha256;
  RunStatus status = RunStatus::kRunning;
  std::string reason;
  std::string started_at;              // UTC ISO-8601, e.g. 2026-12-14T05:01:02.345Z
  std::string ended_at;                // empty while running
  std::string host;
  std::string operator_name;
  std::string rig_version;
  std::string port;
  std::int64_t writer_pid = 0;
  std::int64_t sample_count = 0;
  std::optional<std::int64_t> seed;
  std::optional<BoardInfo> board;
  nlohmann::json link_stats;           // null when none
  std::string signal_unit;             // the scenario's signal unit; empty for runs before schema 3
  nlohmann::json segments;             // the held-out split (docs/database.md); null when none
  std::string failed_phase;            // aborted runs: source, calibrate, plan, connect, stream, score, record
  std::string error_kind;              // aborted runs: the drivers' ErrorKind when the link failed
  int recorded_schema = 0;             // schema version the run was written by (2: migrated)
  // Who and what was tested (schema 5; empty for earlier runs): RunInfo's fields.
  std::string dut;                     // the unit under test's serial number (--dut)
  std::string station;                 // the test station (--station, rig.toml)
  std::string operator_source;         // where operator_name came from: "--operator", "FILE:LINE", "$USER", ...
  std::optional<double> duration_s;    // the run's wall time as the console printed it; none before schema 4
};

// What finish_run stores, in one transaction. The status must agree with the criteria: 'passed'
// needs at least one criterion and none failing, 'failed' at least one failing.
struct RunResult {
  RunStatus status = RunStatus::kFailed;
  std::string reason;
  std::int64_t sample_count = 0;
  std::vector<Metric> metrics;
  std::vector<CriterionRecord> criteria;
  std::vector<Stream> streams;
  nlohmann::json link_stats;           // null for none
  std::string signal_unit;
  nlohmann::json segments;             // null for none
  std::optional<double> duration_s;    // the run's wall time, the figure the console prints
};

struct RunFilter {
  std::optional<std::string> scenario;  // exact name
  std::optional<std::string> since;     // ISO-8601 date or date-time (UTC); started_at >= since
  std::optional<std::int64_t> limit;
  std::optional<std::string> dut;       // exact serial number (--dut)
};

struct StreamInfo {
  StreamKind kind = StreamKind::kRaw;
  StreamEncoding encoding = StreamEncoding::kF64;
  std::int64_t sample_count = 0;
  double rate_hz = 0.0;
  std::int64_t stored_bytes = 0;        // compressed
};

struct OpenOptions {
  bool create = true;                   // false: a missing file is an error
  bool recover = true;                  // abort runs of dead writers at open
  int target_version = -1;              // migrate only up to this version (tests); -1: latest
  // Never creates or modifies a file, needs no write permission (`rig runs`, `show`, `export`,
  // `report`): docs/database.md "Reading without writing". Implies create = false and no
  // recovery (a dead writer's run reads as aborted, as recovery would store it); an older
  // schema is migrated in a private in-memory copy.
  bool read_only = false;
};

// A file that can be a results database: not empty, not ":memory:" or a URI, not a directory or
// device, and either missing (when it may be created) or an SQLite file. Throws rig::InputError
// naming `flag` and the path.
void check_database_path(const std::string& path, bool may_create, const std::string& flag = "--db");

// Largest database a read-only command migrates in memory (an older schema); larger ones must be
// migrated in place by a writing command first.
inline constexpr std::uint64_t kMaxInMemoryMigrationBytes = 512ull << 20;

class ResultsDb {
 public:
  static ResultsDb open(const std::string& path, const OpenOptions& options = {});
  ResultsDb(ResultsDb&&) noexcept;
  ResultsDb& operator=(ResultsDb&&) noexcept;
  ~ResultsDb();

  static int latest_schema_version();
  int schema_version();
  const std::string& path() const { return path_; }

  std::int64_t upsert_board(const BoardInfo& board);
  // Deduplicated by (name, sha256 of content).
  std::int64_t upsert_scenario(const std::string& name, const std::string& file_path, const std::string& content);

  std::int64_t begin_run(const RunInfo& info);
  void add_metric(std::int64_t run_id, const Metric& metric);
  void add_stream(std::int64_t run_id, const Stream& stream);
  // Final status with the last data, one transaction. Only a 'running' run can be finished;
  // throws std::invalid_argument when the status disagrees with the criteria (RunResult).
  void finish_run(std::int64_t run_id, const RunResult& result);
  // The same, storing `streams` too without copying them (a long run's streams are large).
  void finish_run(std::int64_t run_id, const RunResult& result, std::span<const Stream> streams);
  // 'aborted' with the reason; `phase` and `error_kind` (drivers::ErrorKind name) when known.
  void abort_run(std::int64_t run_id, const std::string& reason, const std::string& phase = {},
                 const std::string& error_kind = {}, std::optional<double> duration_s = std::nullopt);

  // Runs left 'running' by a dead writer on this host (or stale on another host) become
  // 'aborted'. Called at open unless OpenOptions::recover is false; returns the runs touched.
  std::vector<std::int64_t> recover();

  std::vector<RunRecord> list_runs(const RunFilter& filter = {});
  std::optional<RunRecord> get_run(std::int64_t run_id);
  std::vector<Metric> get_metrics(std::int64_t run_id);
  std::vector<CriterionRecord> get_criteria(std::int64_t run_id);  // in the order the run judged them
  std::vector<StreamInfo> list_streams(std::int64_t run_id);
  // Decoded samples; throws DbError when the run has no such stream or its checksum fails.
  std::vector<double> get_stream(std::int64_t run_id, StreamKind kind);
  Stream get_stream_raw(std::int64_t run_id, StreamKind kind);  // undecoded words for kC3x32

  sqlite3* handle() { return db_; }  // for tools and tests
  bool read_only() const { return read_only_; }

 private:
  ResultsDb(sqlite3* db, std::string path) : db_(db), path_(std::move(path)) {}
  static ResultsDb open_read_only(const std::string& path);
  void migrate(int target_version);
  // Immutable (lock-free) reads: throws DbError when the file changed since open, i.e. a writer
  // started and checkpointed meanwhile (the rows read may be torn).
  void verify_unchanged() const;
  RunRecord shown(RunRecord r) const;  // a read-only open's view of a dead writer's run
  sqlite3* db_ = nullptr;
  std::string path_;
  bool read_only_ = false;
  struct FileStamp {
    bool set = false;
    std::uint64_t dev = 0, ino = 0, size = 0;
    std::int64_t mtime_ns = 0;
  } stamp_;
};

// UTC now as ISO-8601 with milliseconds and 'Z'.
std::string utc_now_iso8601();
std::string this_host();

}  // namespace rig::db
