// SQLite results database: connection set-up, migrations, run lifecycle, stream encoding.
#include "rig/db/results_db.hpp"

#include <signal.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <limits>
#include <regex>
#include <thread>

#include <fmt/format.h>
#include <sqlite3.h>
#include <zlib.h>

#include "rig/support/errors.hpp"
#include "rig/support/sha256.hpp"
#include "rig/support/text.hpp"
#include "c3x_float.h"

namespace rig::db {
namespace {

// ---- schema: an ordered list of migrations; version k is the k-th entry ----
struct Migration {
  const char* description;
  const char* sql;
  // Data conversion SQL cannot express, run after `sql` inside the same transaction.
  void (*convert)(sqlite3* db, const std::string& path) = nullptr;
};

void recover_schema2_failures(sqlite3* db, const std::string& path);

const Migration kMigrations[] = {
    {"core tables: boards, scenarios, runs, metrics, streams",
     R"sql(
CREATE TABLE IF NOT EXISTS schema_migrations (
  version     INTEGER PRIMARY KEY,
  description TEXT NOT NULL,
  applied_at  TEXT NOT NULL);
CREATE TABLE boards (
  id           INTEGER PRIMARY KEY,
  board_id     INTEGER NOT NULL,
  fw_version   INTEGER NOT NULL,
  float_format TEXT NOT NULL,
  first_seen   TEXT NOT NULL,
  last_seen    TEXT NOT NULL,
  UNIQUE (board_id, fw_version, float_format));
CREATE TABLE scenarios (
  id         INTEGER PRIMARY KEY,
  name       TEXT NOT NULL,
  file_path  TEXT NOT NULL,
  sha256     TEXT NOT NULL,
  content    TEXT NOT NULL,
  first_seen TEXT NOT NULL,
  UNIQUE (name, sha256));
CREATE TABLE runs (
  id           INTEGER PRIMARY KEY,
  scenario_id  INTEGER REFERENCES scenarios(id),
  board_id     INTEGER REFERENCES boards(id),
  started_at   TEXT NOT NULL,
  ended_at     TEXT,
  host         TEXT NOT NULL,
  operator     TEXT NOT NULL DEFAULT '',
  rig_version  TEXT NOT NULL DEFAULT '',
  port         TEXT NOT NULL DEFAULT '',
  status       TEXT NOT NULL CHECK (status IN ('running', 'passed', 'failed', 'aborted')),
  reason       TEXT NOT NULL DEFAULT '',
  writer_pid   INTEGER NOT NULL,
  sample_count INTEGER NOT NULL DEFAULT 0,
  seed         INTEGER,
  link_stats   TEXT);
CREATE TABLE metrics (
  id          INTEGER PRIMARY KEY,
  run_id      INTEGER NOT NULL REFERENCES runs(id) ON DELETE CASCADE,
  name        TEXT NOT NULL,
  value       REAL,
  unit        TEXT NOT NULL DEFAULT '',
  limit_text  TEXT NOT NULL DEFAULT '',
  limit_value REAL,
  comparison  TEXT NOT NULL DEFAULT '',
  pass        INTEGER CHECK (pass IN (0, 1)),
  detail      TEXT,
  UNIQUE (run_id, name));
CREATE TABLE streams (
  id           INTEGER PRIMARY KEY,
  run_id       INTEGER NOT NULL REFERENCES runs(id) ON DELETE CASCADE,
  kind         TEXT NOT NULL CHECK (kind IN ('raw', 'board', 'reference')),
  encoding     TEXT NOT NULL CHECK (encoding IN ('f64le', 'f32le', 'c3x32le')),
  compression  TEXT NOT NULL CHECK (compression IN ('zlib')),
  sample_count INTEGER NOT NULL,
  rate_hz      REAL NOT NULL,
  raw_bytes    INTEGER NOT NULL,
  crc32        INTEGER NOT NULL,
  data         BLOB NOT NULL,
  UNIQUE (run_id, kind));
)sql"},
    {"indexes for listing runs",
     R"sql(
CREATE INDEX runs_started_at ON runs(started_at);
CREATE INDEX runs_status ON runs(status);
CREATE INDEX runs_scenario ON runs(scenario_id);
)sql"},
    {"criteria as rows of their own (metric, comparison, limits, value, unit, verdict); metrics keep "
     "measurements only; runs get the signal unit, the held-out split and the failing phase",
     R"sql(
CREATE TABLE criteria (
  id          INTEGER PRIMARY KEY,
  run_id      INTEGER NOT NULL REFERENCES runs(id) ON DELETE CASCADE,
  metric      TEXT NOT NULL,
  grp         TEXT NOT NULL DEFAULT '',
  comparison  TEXT NOT NULL,
  limit_lo    REAL,
  limit_hi    REAL,
  value       REAL,
  unit        TEXT NOT NULL DEFAULT '',
  pass        INTEGER NOT NULL CHECK (pass IN (0, 1)),
  marginal    INTEGER NOT NULL DEFAULT 0 CHECK (marginal IN (0, 1)),
  keys        TEXT NOT NULL DEFAULT '',
  origin      TEXT NOT NULL DEFAULT 'run' CHECK (origin IN ('run', 'schema-2', 'schema-2-reason')),
  CHECK (marginal = 0 OR pass = 1),
  CHECK (origin <> 'run' OR comparison IN ('>=', '<=', 'within', '==')),
  CHECK (comparison NOT IN ('>=', '>', 'within', '==') OR limit_lo IS NOT NULL),
  CHECK (comparison NOT IN ('<=', '<', 'within', '==') OR limit_hi IS NOT NULL));
CREATE INDEX criteria_run ON criteria(run_id);
INSERT INTO criteria (run_id, metric, comparison, limit_lo, limit_hi, value, unit, pass, origin)
  SELECT run_id, name, comparison,
         CASE WHEN comparison IN ('>=', '>', '==') THEN limit_value END,
         CASE WHEN comparison IN ('<=', '<', '==') THEN limit_value END,
         value, unit, pass, 'schema-2'
  FROM metrics WHERE pass IS NOT NULL ORDER BY id;
CREATE TABLE metrics_v3 (
  id      INTEGER PRIMARY KEY,
  run_id  INTEGER NOT NULL REFERENCES runs(id) ON DELETE CASCADE,
  name    TEXT NOT NULL,
  value   REAL,
  unit    TEXT NOT NULL DEFAULT '',
  grp     TEXT NOT NULL DEFAULT '',
  detail  TEXT,
  UNIQUE (run_id, name));
INSERT INTO metrics_v3 (id, run_id, name, value, unit, detail)
  SELECT id, run_id, name, value, unit, detail FROM metrics ORDER BY id;
DROP TABLE metrics;
ALTER TABLE metrics_v3 RENAME TO metrics;
ALTER TABLE runs ADD COLUMN recorded_schema INTEGER NOT NULL DEFAULT 3;
UPDATE runs SET recorded_schema = 2;
ALTER TABLE runs ADD COLUMN signal_unit TEXT NOT NULL DEFAULT '';
ALTER TABLE runs ADD COLUMN segments TEXT;
ALTER TABLE runs ADD COLUMN failed_phase TEXT;
ALTER TABLE runs ADD COLUMN error_kind TEXT;
)sql",
     recover_schema2_failures},
    {"runs get the wall time the console prints (duration_s); criteria keep their metric's marginal band",
     R"sql(
ALTER TABLE runs ADD COLUMN duration_s REAL;
ALTER TABLE criteria ADD COLUMN marginal_band REAL NOT NULL DEFAULT 0 CHECK (marginal_band >= 0);
)sql"},
    {"who and what was tested: the unit under test's serial number, the test station, where the operator's "
     "name came from",
     R"sql(
ALTER TABLE runs ADD COLUMN dut TEXT NOT NULL DEFAULT '';
ALTER TABLE runs ADD COLUMN station TEXT NOT NULL DEFAULT '';
ALTER TABLE runs ADD COLUMN operator_source TEXT NOT NULL DEFAULT '';
CREATE INDEX runs_dut ON runs(dut);
)sql"},
};
constexpr int kLatestVersion = static_cast<int>(sizeof kMigrations / sizeof kMigrations[0]);

[[noreturn]] void fail(sqlite3* db, const std::string& path, const std::string& step, int rc) {
  throw DbError(fmt::format("results database {}: {}: {} (sqlite code {})", path, step,
                            db ? sqlite3_errmsg(db) : sqlite3_errstr(rc), rc),
                rc & 0xFF);
}

std::string short_sql(const std::string& sql) {
  std::string s;
  for (char c : sql) {
    if (c == '\n' || c == '\t') c = ' ';
    if (!(c == ' ' && !s.empty() && s.back() == ' ')) s.push_back(c);
  }
  while (!s.empty() && s.front() == ' ') s.erase(s.begin());
  return s.size() > 70 ? s.substr(0, 70) + "..." : s;
}

// A prepared statement, finalized on scope exit.
class Stmt {
 public:
  Stmt(sqlite3* db, const std::string& path, std::string sql) : db_(db), path_(path), sql_(std::move(sql)) {
    const int rc = sqlite3_prepare_v2(db_, sql_.c_str(), -1, &st_, nullptr);
    if (rc != SQLITE_OK) fail(db_, path_, "prepare " + short_sql(sql_), rc);
  }
  Stmt(const Stmt&) = delete;
  Stmt& operator=(const Stmt&) = delete;
  ~Stmt() { sqlite3_finalize(st_); }

  Stmt& bind(int i, std::int64_t v) { return check(sqlite3_bind_int64(st_, i, v)); }
  Stmt& bind(int i, double v) {
    return check(std::isnan(v) ? sqlite3_bind_null(st_, i) : sqlite3_bind_double(st_, i, v));
  }
  Stmt& bind(int i, const std::string& v) {
    return check(sqlite3_bind_text(st_, i, v.data(), static_cast<int>(v.size()), SQLITE_TRANSIENT));
  }
  Stmt& bind_null(int i) { return check(sqlite3_bind_null(st_, i)); }
  template <class T>
  Stmt& bind(int i, const std::optional<T>& v) {
    return v ? bind(i, *v) : bind_null(i);
  }
  Stmt& bind_blob(int i, const std::vector<unsigned char>& b) {
    return check(sqlite3_bind_blob64(st_, i, b.data(), b.size(), SQLITE_STATIC));
  }

  // true: a row is ready; false: done.
  bool step() {
    const int rc = sqlite3_step(st_);
    if (rc == SQLITE_ROW) return true;
    if (rc == SQLITE_DONE) return false;
    fail(db_, path_, short_sql(sql_), rc);
  }
  void run() {
    while (step()) {
    }
  }

  sqlite3_stmt* handle() { return st_; }
  bool is_null(int c) { return sqlite3_column_type(st_, c) == SQLITE_NULL; }
  std::int64_t i64(int c) { return sqlite3_column_int64(st_, c); }
  double real(int c) { return is_null(c) ? std::numeric_limits<double>::quiet_NaN() : sqlite3_column_double(st_, c); }
  std::string text(int c) {
    const auto* p = sqlite3_column_text(st_, c);
    return p ? std::string(reinterpret_cast<const char*>(p), static_cast<std::size_t>(sqlite3_column_bytes(st_, c)))
             : std::string{};
  }
  std::vector<unsigned char> blob(int c) {
    const auto* p = static_cast<const unsigned char*>(sqlite3_column_blob(st_, c));
    const auto n = static_cast<std::size_t>(sqlite3_column_bytes(st_, c));
    return p ? std::vector<unsigned char>(p, p + n) : std::vector<unsigned char>{};
  }

 private:
  Stmt& check(int rc) {
    if (rc != SQLITE_OK) fail(db_, path_, "bind " + short_sql(sql_), rc);
    return *this;
  }
  sqlite3* db_;
  const std::string& path_;
  std::string sql_;
  sqlite3_stmt* st_ = nullptr;
};

void exec(sqlite3* db, const std::string& path, const std::string& sql, const std::string& step = {}) {
  char* err = nullptr;
  const int rc = sqlite3_exec(db, sql.c_str(), nullptr, nullptr, &err);
  if (rc != SQLITE_OK) {
    std::string msg = err ? err : sqlite3_errstr(rc);
    sqlite3_free(err);
    throw DbError(fmt::format("results database {}: {}: {} (sqlite code {})", path,
                              step.empty() ? short_sql(sql) : step, msg, rc),
                  rc & 0xFF);
  }
}

// Runs `sql` retrying on SQLITE_BUSY / SQLITE_LOCKED for up to `limit`: the busy handler
// already waits kBusyTimeoutMs, but WAL mode returns BUSY without calling it in a few cases
// (another connection recovering the WAL, a checkpoint in progress).
void exec_retrying(sqlite3* db, const std::string& path, const std::string& sql,
                   std::chrono::milliseconds limit = std::chrono::milliseconds(3 * kBusyTimeoutMs)) {
  const auto deadline = std::chrono::steady_clock::now() + limit;
  int delay_ms = 5;
  for (;;) {
    const int rc = sqlite3_exec(db, sql.c_str(), nullptr, nullptr, nullptr);
    if (rc == SQLITE_OK) return;
    const int primary = rc & 0xFF;
    if ((primary != SQLITE_BUSY && primary != SQLITE_LOCKED) || std::chrono::steady_clock::now() > deadline)
      fail(db, path, sql, rc);
    std::this_thread::sleep_for(std::chrono::milliseconds(delay_ms));
    delay_ms = std::min(delay_ms * 2, 100);
  }
}

// BEGIN IMMEDIATE ... COMMIT; rolls back when the scope is left by an exception.
class WriteTxn {
 public:
  WriteTxn(sqlite3* db, const std::string& path) : db_(db), path_(path) { exec_retrying(db_, path_, "BEGIN IMMEDIATE"); }
  WriteTxn(const WriteTxn&) = delete;
  WriteTxn& operator=(const WriteTxn&) = delete;
  void commit() {
    exec_retrying(db_, path_, "COMMIT");
    done_ = true;
  }
  ~WriteTxn() {
    if (!done_) sqlite3_exec(db_, "ROLLBACK", nullptr, nullptr, nullptr);
  }

 private:
  sqlite3* db_;
  const std::string& path_;
  bool done_ = false;
};

int read_user_version(sqlite3* db, const std::string& path) {
  Stmt st(db, path, "PRAGMA user_version");
  return st.step() ? static_cast<int>(st.i64(0)) : 0;
}

bool pid_alive(std::int64_t pid) {
  if (pid <= 0) return false;
  if (::kill(static_cast<pid_t>(pid), 0) == 0) return true;
  return errno == EPERM;  // exists, owned by someone else
}

// A JSON column as stored. Text that does not parse (a database written before the UTF-8 checks
// may hold invalid bytes, which the parser refuses) comes back as {"unparsed": TEXT}, the text
// made valid UTF-8, instead of a value that cannot be printed.
nlohmann::json stored_json(const std::string& text) {
  nlohmann::json j = nlohmann::json::parse(text, nullptr, false);
  if (j.is_discarded()) return nlohmann::json{{"unparsed", utf8_replacing_invalid(text)}};
  return j;
}

// JSON for a column: valid UTF-8 whatever the strings inside hold.
std::string json_text(const nlohmann::json& j) { return j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace); }

// A free text the rig composed (a reason, a host name, a file path): stored as valid UTF-8, any
// invalid byte as \xNN (rig::escape_bytes).
std::string stored_text(const std::string& s) { return is_valid_utf8(s) ? s : escape_bytes(s); }

// ---- stream payloads ----
// More samples than any run stores (rig::kMaxRunSamples is far below): a row claiming more is
// corrupt, and is refused before its size is allocated.
constexpr std::int64_t kMaxStoredSamples = std::int64_t{1} << 28;

void put_u32(std::vector<unsigned char>& out, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) out.push_back(static_cast<unsigned char>((v >> (8 * i)) & 0xFF));
}
void put_u64(std::vector<unsigned char>& out, std::uint64_t v) {
  for (int i = 0; i < 8; ++i) out.push_back(static_cast<unsigned char>((v >> (8 * i)) & 0xFF));
}
std::uint32_t get_u32(const unsigned char* p) {
  std::uint32_t v = 0;
  for (int i = 3; i >= 0; --i) v = (v << 8) | p[i];
  return v;
}
std::uint64_t get_u64(const unsigned char* p) {
  std::uint64_t v = 0;
  for (int i = 7; i >= 0; --i) v = (v << 8) | p[i];
  return v;
}
std::size_t sample_width(StreamEncoding e) { return e == StreamEncoding::kF64 ? 8 : 4; }

// The payload's bytes [from, from + count samples) into `out` (cleared first).
void encode_samples(const Stream& s, std::size_t from, std::size_t count, std::vector<unsigned char>& out) {
  out.clear();
  switch (s.encoding) {
    case StreamEncoding::kF64:
      for (std::size_t i = from; i < from + count; ++i) {
        std::uint64_t bits;
        std::memcpy(&bits, &s.values[i], 8);
        put_u64(out, bits);
      }
      break;
    case StreamEncoding::kF32:
      for (std::size_t i = from; i < from + count; ++i) {
        const float f = static_cast<float>(s.values[i]);
        std::uint32_t bits;
        std::memcpy(&bits, &f, 4);
        put_u32(out, bits);
      }
      break;
    case StreamEncoding::kC3x32:
      for (std::size_t i = from; i < from + count; ++i) put_u32(out, s.words[i]);
      break;
  }
}

// A stream's payload as stored: a zlib stream (RFC 1950), Huffman coding only, and the CRC-32 of
// the uncompressed bytes. The low bits of sample words are noise, so LZ77 matching finds little;
// level 6 took ~5x the time of level 1 and Huffman-only ~1/3 of level 1's, for 4 % and 9 % more
// bytes (docs/performance.md). Any zlib inflate reads it. Encoded and compressed in chunks: the
// whole uncompressed payload never exists in memory (a long run's streams are large).
struct PackedPayload {
  std::vector<unsigned char> data;
  std::uint64_t raw_bytes = 0;
  std::uint32_t crc = 0;
};
PackedPayload pack_payload(const Stream& s, const std::string& path) {
  constexpr std::size_t kChunkSamples = 16384;
  z_stream z{};
  if (deflateInit2(&z, kStreamCompressionLevel, Z_DEFLATED, 15, 8, Z_HUFFMAN_ONLY) != Z_OK)
    throw DbError(fmt::format("results database {}: zlib deflateInit2 failed", path));
  struct End {
    z_stream* z;
    ~End() { deflateEnd(z); }
  } end{&z};
  PackedPayload out;
  // Room for the whole zlib stream at once: growing by doubling would hold old and new buffers.
  const std::size_t width = s.encoding == StreamEncoding::kF64 ? 8 : 4;
  out.data.reserve(deflateBound(&z, static_cast<uLong>(std::min<std::size_t>(s.sample_count() * width, 1ull << 40))));
  uLong crc = crc32(0L, Z_NULL, 0);
  std::vector<unsigned char> chunk;
  unsigned char buffer[65536];
  const std::size_t n = s.sample_count();
  std::size_t done = 0;
  for (;;) {
    const std::size_t count = std::min(kChunkSamples, n - done);
    encode_samples(s, done, count, chunk);
    done += count;
    crc = crc32(crc, chunk.data(), static_cast<uInt>(chunk.size()));
    out.raw_bytes += chunk.size();
    z.next_in = chunk.data();
    z.avail_in = static_cast<uInt>(chunk.size());
    const int flush = done == n ? Z_FINISH : Z_NO_FLUSH;
    int rc = Z_OK;
    do {
      z.next_out = buffer;
      z.avail_out = sizeof buffer;
      rc = deflate(&z, flush);
      if (rc == Z_STREAM_ERROR) throw DbError(fmt::format("results database {}: zlib deflate failed", path));
      out.data.insert(out.data.end(), buffer, buffer + (sizeof buffer - z.avail_out));
    } while (z.avail_out == 0 || (flush == Z_FINISH && rc != Z_STREAM_END));
    if (done == n) break;
  }
  out.crc = static_cast<std::uint32_t>(crc);
  return out;
}

std::uint32_t crc32_of(const unsigned char* b, std::size_t size) {
  uLong crc = crc32(0L, Z_NULL, 0);
  std::size_t off = 0;
  while (off < size) {  // zlib's length is a uInt
    const auto chunk = static_cast<uInt>(std::min<std::size_t>(size - off, 1u << 30));
    crc = crc32(crc, b + off, chunk);
    off += chunk;
  }
  return static_cast<std::uint32_t>(crc);
}

StreamEncoding encoding_from_string(const std::string& s) {
  if (s == "f64le") return StreamEncoding::kF64;
  if (s == "f32le") return StreamEncoding::kF32;
  if (s == "c3x32le") return StreamEncoding::kC3x32;
  throw DbError("unknown stream encoding '" + s + "'");
}

void check_run_running(sqlite3* db, const std::string& path, std::int64_t run_id) {
  Stmt st(db, path, "SELECT status FROM runs WHERE id = ?");
  st.bind(1, run_id);
  if (!st.step()) throw DbError(fmt::format("results database {}: no run {}", path, run_id));
  const std::string status = st.text(0);
  if (status != "running")
    throw DbError(fmt::format("results database {}: run {} is {}, not running: no more data accepted", path, run_id,
                              status));
}

void insert_metric(sqlite3* db, const std::string& path, std::int64_t run_id, const Metric& m) {
  Stmt st(db, path,
          "INSERT INTO metrics (run_id, name, value, unit, grp, detail) VALUES (?, ?, ?, ?, ?, ?) "
          "ON CONFLICT (run_id, name) DO UPDATE SET value = excluded.value, unit = excluded.unit, "
          "grp = excluded.grp, detail = excluded.detail");
  st.bind(1, run_id).bind(2, m.name).bind(3, m.value).bind(4, m.unit).bind(5, m.group);
  if (m.detail.is_null()) st.bind_null(6); else st.bind(6, json_text(m.detail));
  st.run();
}

void insert_criterion(sqlite3* db, const std::string& path, std::int64_t run_id, const CriterionRecord& c) {
  static const char* const kComparisons[] = {">=", "<=", "within", "=="};
  if (std::find(std::begin(kComparisons), std::end(kComparisons), c.comparison) == std::end(kComparisons))
    throw std::invalid_argument(fmt::format("criterion {}: comparison '{}' is not >=, <=, within or ==", c.metric,
                                            c.comparison));
  if (c.marginal && !c.pass) throw std::invalid_argument(fmt::format("criterion {}: marginal but failed", c.metric));
  Stmt st(db, path,
          "INSERT INTO criteria (run_id, metric, grp, comparison, limit_lo, limit_hi, value, unit, pass, marginal, "
          "keys, origin, marginal_band) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)");
  st.bind(1, run_id).bind(2, c.metric).bind(3, c.group).bind(4, c.comparison).bind(5, c.lower).bind(6, c.upper);
  st.bind(7, c.value).bind(8, c.unit).bind(9, static_cast<std::int64_t>(c.pass ? 1 : 0));
  st.bind(10, static_cast<std::int64_t>(c.marginal ? 1 : 0)).bind(11, c.keys).bind(12, c.origin);
  st.bind(13, std::isfinite(c.marginal_band) && c.marginal_band > 0 ? c.marginal_band : 0.0);
  st.run();
}

// Schema 2 kept one metrics row per name, so of a metric limited twice only the last limit
// survived, and a failing limit could be overwritten by a passing one. Its runner wrote every
// failure into the run's reason ("NAME = VALUE, limit CMP LIMIT" or "NAME was not measured (limit
// CMP LIMIT)", joined by "; "), so a failure with no failing row is recovered from there.
void recover_schema2_failures(sqlite3* db, const std::string& path) {
  struct Failure {
    std::int64_t run;
    std::string metric, comparison, limit;
    std::optional<double> value;
  };
  static const std::regex kMeasured(R"(^([A-Za-z0-9_]+) = (\S+), limit (>=|<=|<|>) (\S+)$)");
  static const std::regex kNotMeasured(R"(^([A-Za-z0-9_]+) was not measured \(limit (>=|<=|<|>) (\S+)\)$)");
  std::vector<Failure> failures;
  {
    Stmt st(db, path, "SELECT id, reason FROM runs WHERE status = 'failed' AND recorded_schema = 2");
    while (st.step()) {
      const std::int64_t run = st.i64(0);
      const std::string reason = st.text(1);
      std::size_t from = 0;
      while (from <= reason.size()) {
        std::size_t to = reason.find("; ", from);
        if (to == std::string::npos) to = reason.size();
        const std::string part = reason.substr(from, to - from);
        std::smatch m;
        if (std::regex_match(part, m, kMeasured)) {
          char* end = nullptr;
          const double v = std::strtod(m[2].str().c_str(), &end);
          failures.push_back({run, m[1], m[3], m[4], std::optional<double>(v)});
        } else if (std::regex_match(part, m, kNotMeasured)) {
          failures.push_back({run, m[1], m[2], m[3], std::nullopt});
        }
        from = to + 2;
      }
    }
  }
  for (const auto& f : failures) {
    char* end = nullptr;
    const double limit = std::strtod(f.limit.c_str(), &end);
    if (end == f.limit.c_str() || *end != '\0') continue;
    bool stored = false;
    {
      Stmt st(db, path, "SELECT limit_lo, limit_hi FROM criteria WHERE run_id = ? AND metric = ? AND comparison = ? AND pass = 0");
      st.bind(1, f.run).bind(2, f.metric).bind(3, f.comparison);
      while (st.step()) {
        const double stored_limit = st.is_null(0) ? st.real(1) : st.real(0);
        if (fmt::format("{:g}", stored_limit) == f.limit) stored = true;
      }
    }
    if (stored) continue;
    std::string unit;
    {
      Stmt st(db, path, "SELECT unit FROM metrics WHERE run_id = ? AND name = ?");
      st.bind(1, f.run).bind(2, f.metric);
      if (st.step()) unit = st.text(0);
    }
    const bool lower = f.comparison == ">=" || f.comparison == ">";
    Stmt ins(db, path,
             "INSERT INTO criteria (run_id, metric, comparison, limit_lo, limit_hi, value, unit, pass, origin) "
             "VALUES (?, ?, ?, ?, ?, ?, ?, 0, 'schema-2-reason')");
    ins.bind(1, f.run).bind(2, f.metric).bind(3, f.comparison);
    if (lower) ins.bind(4, limit).bind_null(5); else ins.bind_null(4).bind(5, limit);
    ins.bind(6, f.value.value_or(std::numeric_limits<double>::quiet_NaN())).bind(7, unit);
    ins.run();
  }
}

void insert_stream(sqlite3* db, const std::string& path, std::int64_t run_id, const Stream& s) {
  if (s.encoding == StreamEncoding::kC3x32 ? !s.values.empty() : !s.words.empty())
    throw std::invalid_argument("stream: samples in the wrong field for its encoding");
  const PackedPayload packed = pack_payload(s, path);
  // The row gets a zeroblob of the right size and the bytes go in through incremental blob I/O:
  // binding the blob would make SQLite build the whole record, a second copy of the stream.
  {
    Stmt st(db, path,
            "INSERT INTO streams (run_id, kind, encoding, compression, sample_count, rate_hz, raw_bytes, crc32, data) "
            "VALUES (?, ?, ?, 'zlib', ?, ?, ?, ?, zeroblob(?)) ON CONFLICT (run_id, kind) DO UPDATE SET "
            "encoding = excluded.encoding, compression = excluded.compression, sample_count = excluded.sample_count, "
            "rate_hz = excluded.rate_hz, raw_bytes = excluded.raw_bytes, crc32 = excluded.crc32, data = excluded.data");
    st.bind(1, run_id).bind(2, to_string(s.kind)).bind(3, to_string(s.encoding));
    st.bind(4, static_cast<std::int64_t>(s.sample_count())).bind(5, s.rate_hz);
    st.bind(6, static_cast<std::int64_t>(packed.raw_bytes)).bind(7, static_cast<std::int64_t>(packed.crc));
    st.bind(8, static_cast<std::int64_t>(packed.data.size()));
    st.run();
  }
  Stmt row(db, path, "SELECT id FROM streams WHERE run_id = ? AND kind = ?");
  row.bind(1, run_id).bind(2, to_string(s.kind));
  if (!row.step()) throw DbError(fmt::format("results database {}: stream row missing after insert", path));
  sqlite3_blob* blob = nullptr;
  int rc = sqlite3_blob_open(db, "main", "streams", "data", row.i64(0), 1, &blob);
  if (rc != SQLITE_OK) fail(db, path, "open stream blob", rc);
  constexpr std::size_t kChunk = 1 << 20;
  for (std::size_t off = 0; off < packed.data.size() && rc == SQLITE_OK; off += kChunk)
    rc = sqlite3_blob_write(blob, packed.data.data() + off, static_cast<int>(std::min(kChunk, packed.data.size() - off)),
                            static_cast<int>(off));
  const int closed = sqlite3_blob_close(blob);
  if (rc != SQLITE_OK) fail(db, path, "write stream blob", rc);
  if (closed != SQLITE_OK) fail(db, path, "close stream blob", closed);
}

const char* kRunSelect =
    "SELECT r.id, COALESCE(s.name, ''), COALESCE(s.sha256, ''), r.status, r.reason, r.started_at, "
    "COALESCE(r.ended_at, ''), r.host, r.operator, r.rig_version, r.port, r.writer_pid, r.sample_count, r.seed, "
    "b.board_id, b.fw_version, b.float_format, r.link_stats, r.signal_unit, r.segments, "
    "COALESCE(r.failed_phase, ''), COALESCE(r.error_kind, ''), r.recorded_schema, r.duration_s, r.dut, r.station, "
    "r.operator_source "
    "FROM runs r LEFT JOIN scenarios s ON s.id = r.scenario_id LEFT JOIN boards b ON b.id = r.board_id ";

RunRecord read_run(Stmt& st) {
  RunRecord r;
  r.id = st.i64(0);
  r.scenario = st.text(1);
  r.scenario_sha256 = st.text(2);
  r.status = run_status_from_string(st.text(3));
  r.reason = st.text(4);
  r.started_at = st.text(5);
  r.ended_at = st.text(6);
  r.host = st.text(7);
  r.operator_name = st.text(8);
  r.rig_version = st.text(9);
  r.port = st.text(10);
  r.writer_pid = st.i64(11);
  r.sample_count = st.i64(12);
  if (!st.is_null(13)) r.seed = st.i64(13);
  if (!st.is_null(14))
    r.board = BoardInfo{static_cast<std::uint32_t>(st.i64(14)), static_cast<std::uint32_t>(st.i64(15)), st.text(16)};
  if (!st.is_null(17)) r.link_stats = stored_json(st.text(17));
  r.signal_unit = st.text(18);
  if (!st.is_null(19)) r.segments = stored_json(st.text(19));
  r.failed_phase = st.text(20);
  r.error_kind = st.text(21);
  r.recorded_schema = static_cast<int>(st.i64(22));
  if (!st.is_null(23)) r.duration_s = st.real(23);
  r.dut = st.text(24);
  r.station = st.text(25);
  r.operator_source = st.text(26);
  return r;
}

}  // namespace

bool DbError::is_infrastructure() const noexcept {
  switch (sqlite_code_) {
    case SQLITE_BUSY:
    case SQLITE_LOCKED:
    case SQLITE_READONLY:
    case SQLITE_IOERR:
    case SQLITE_FULL:
    case SQLITE_PROTOCOL:
      return true;
    default:
      return false;
  }
}

// ---- enums ----
std::string to_string(RunStatus s) {
  switch (s) {
    case RunStatus::kRunning: return "running";
    case RunStatus::kPassed: return "passed";
    case RunStatus::kFailed: return "failed";
    case RunStatus::kAborted: return "aborted";
  }
  return "?";
}
RunStatus run_status_from_string(const std::string& s) {
  if (s == "running") return RunStatus::kRunning;
  if (s == "passed") return RunStatus::kPassed;
  if (s == "failed") return RunStatus::kFailed;
  if (s == "aborted") return RunStatus::kAborted;
  throw DbError("unknown run status '" + s + "'");
}
std::string to_string(StreamKind k) {
  switch (k) {
    case StreamKind::kRaw: return "raw";
    case StreamKind::kBoard: return "board";
    case StreamKind::kReference: return "reference";
  }
  return "?";
}
StreamKind stream_kind_from_string(const std::string& s) {
  if (s == "raw") return StreamKind::kRaw;
  if (s == "board") return StreamKind::kBoard;
  if (s == "reference") return StreamKind::kReference;
  throw std::invalid_argument("unknown stream kind '" + s + "' (raw, board or reference)");
}
std::string to_string(StreamEncoding e) {
  switch (e) {
    case StreamEncoding::kF64: return "f64le";
    case StreamEncoding::kF32: return "f32le";
    case StreamEncoding::kC3x32: return "c3x32le";
  }
  return "?";
}

// The board's own decoder (dsp-bridge/c3x), exact: every C3x single is a double.
double c3x_word_to_double(std::uint32_t word) noexcept { return c3x_to_double(word); }

Stream Stream::from_doubles(StreamKind kind, double rate_hz, std::span<const double> v, StreamEncoding enc) {
  if (enc == StreamEncoding::kC3x32) throw std::invalid_argument("Stream::from_doubles: use from_c3x_words");
  Stream s;
  s.kind = kind;
  s.encoding = enc;
  s.rate_hz = rate_hz;
  s.values.assign(v.begin(), v.end());
  return s;
}
Stream Stream::from_c3x_words(StreamKind kind, double rate_hz, std::span<const std::uint32_t> w) {
  Stream s;
  s.kind = kind;
  s.encoding = StreamEncoding::kC3x32;
  s.rate_hz = rate_hz;
  s.words.assign(w.begin(), w.end());
  return s;
}

std::string utc_now_iso8601() {
  const auto now = std::chrono::system_clock::now();
  const auto ms = std::chrono::duration_cast<std::chrono::milliseconds>(now.time_since_epoch()).count() % 1000;
  const std::time_t t = std::chrono::system_clock::to_time_t(now);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%S", &tm);
  return fmt::format("{}.{:03d}Z", buf, static_cast<int>(ms));
}

std::string this_host() {
  char buf[256] = {};
  if (gethostname(buf, sizeof buf - 1) != 0) return "unknown";
  return buf;
}

// ---- opening ----
namespace {

bool file_exists(const std::string& p) {
  struct stat st {};
  return ::lstat(p.c_str(), &st) == 0;
}

// A URI for sqlite3_open_v2 with SQLITE_OPEN_URI: the absolute path, percent-encoded.
std::string file_uri(const std::string& path, const char* query) {
  const std::string abs = std::filesystem::absolute(path).lexically_normal().string();
  std::string uri = "file:";
  for (unsigned char c : abs) {
    if (std::isalnum(c) || c == '/' || c == '-' || c == '_' || c == '.' || c == '~') uri += static_cast<char>(c);
    else uri += fmt::format("%{:02X}", c);
  }
  return uri + "?" + query;
}

}  // namespace

void check_database_path(const std::string& path, bool may_create, const std::string& flag) {
  auto refuse = [&](const std::string& why) { throw rig::InputError(flag, std::nullopt, path, why); };
  if (path.empty()) refuse("an empty path: give the results database file (default rig-results.sqlite)");
  if (path == ":memory:" || path.rfind("file:", 0) == 0)
    refuse("the results database is a file; SQLite's in-memory and URI names would store the run nowhere");
  if (!is_valid_utf8(path)) refuse("not valid UTF-8");
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) {
    if (errno != ENOENT) refuse(fmt::format("cannot read: {}", std::strerror(errno)));
    if (!may_create) refuse("no such results database (nothing recorded yet? choose one with --db)");
    const std::string folder = std::filesystem::path(path).parent_path().string();
    struct stat fs {};
    if (!folder.empty() && (::stat(folder.c_str(), &fs) != 0 || !S_ISDIR(fs.st_mode)))
      refuse(fmt::format("folder {} does not exist", folder));
    return;
  }
  if (S_ISDIR(st.st_mode)) refuse("is a directory, not a results database file");
  if (!S_ISREG(st.st_mode)) refuse("not a regular file (a device, FIFO or socket cannot hold a results database)");
  if (st.st_size == 0) {
    if (may_create) return;  // an empty file is an empty SQLite database: a writer creates the schema
    refuse("an empty file (0 bytes): no results database here");
  }
  char header[16] = {};
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) refuse(fmt::format("cannot read: {}", std::strerror(errno)));
  const std::size_t got = std::fread(header, 1, sizeof header, f);
  std::fclose(f);
  if (got != sizeof header || std::memcmp(header, "SQLite format 3\0", 16) != 0)
    refuse(fmt::format("not an SQLite database (it starts {})", rig::excerpt(std::string_view(header, got), 16)));
}

ResultsDb ResultsDb::open(const std::string& path, const OpenOptions& options) {
  if (options.read_only) return open_read_only(path);
  check_database_path(path, options.create);
  sqlite3* raw = nullptr;
  const int flags = SQLITE_OPEN_READWRITE | (options.create ? SQLITE_OPEN_CREATE : 0) | SQLITE_OPEN_NOMUTEX;
  const int rc = sqlite3_open_v2(path.c_str(), &raw, flags, nullptr);
  if (rc != SQLITE_OK) {
    const std::string msg = raw ? sqlite3_errmsg(raw) : sqlite3_errstr(rc);
    sqlite3_close(raw);
    throw DbError(fmt::format("results database {}: open: {} (sqlite code {})", path, msg, rc), rc & 0xFF);
  }
  ResultsDb db(raw, path);
  sqlite3_extended_result_codes(raw, 0);
  sqlite3_busy_timeout(raw, kBusyTimeoutMs);
  exec(raw, path, "PRAGMA foreign_keys = ON");
  const int found = read_user_version(raw, path);  // refuse before touching anything
  if (found > kLatestVersion)
    throw DbError(fmt::format(
        "results database {}: schema version {} is newer than this rig knows ({}); use a newer rig", path, found,
        kLatestVersion));
  exec_retrying(raw, path, "PRAGMA journal_mode = WAL");
  exec(raw, path, "PRAGMA synchronous = NORMAL");  // WAL + NORMAL: durable up to the last checkpointed commit
  db.migrate(options.target_version < 0 ? kLatestVersion : std::min(options.target_version, kLatestVersion));
  if (options.recover) db.recover();
  return db;
}

// Reading without writing (docs/database.md). SQLite's read-only connections to a WAL database
// create -wal and -shm files when none exist and leave them behind, and fail without write
// permission on the folder. So:
//   - a -wal file exists (a writer has the database open, or one died): open with mode=ro; the
//     writer's -wal and -shm are used as they are, nothing new is created;
//   - no -wal (nobody has it open; everything is in the main file): open immutable, which takes
//     no locks and creates nothing. A writer that starts meanwhile and checkpoints would change
//     the file under the reads: every read checks the file is unchanged afterwards and fails
//     with "changed while it was read" instead of returning torn rows;
//   - a -wal without its -shm (removed by hand) is refused: reading it would create the -shm.
// An older schema is migrated in a private in-memory copy; a newer one is refused.
ResultsDb ResultsDb::open_read_only(const std::string& path) {
  check_database_path(path, false);
  const bool wal = file_exists(path + "-wal"), shm = file_exists(path + "-shm");
  if (wal && !shm)
    throw rig::InputError("--db", std::nullopt, path,
                          "has a write-ahead log (-wal) but no -shm index: a read-only command cannot read it without "
                          "creating one; open it once with a writing command (rig run) to fold the log in");
  sqlite3* raw = nullptr;
  const std::string uri = file_uri(path, wal ? "mode=ro" : "mode=ro&immutable=1");
  const int rc = sqlite3_open_v2(uri.c_str(), &raw, SQLITE_OPEN_READONLY | SQLITE_OPEN_URI | SQLITE_OPEN_NOMUTEX, nullptr);
  if (rc != SQLITE_OK) {
    const std::string msg = raw ? sqlite3_errmsg(raw) : sqlite3_errstr(rc);
    sqlite3_close(raw);
    throw DbError(fmt::format("results database {}: open read-only: {} (sqlite code {})", path, msg, rc));
  }
  ResultsDb db(raw, path);
  db.read_only_ = true;
  sqlite3_extended_result_codes(raw, 0);
  sqlite3_busy_timeout(raw, kBusyTimeoutMs);
  if (!wal) {
    struct stat st {};
    if (::stat(path.c_str(), &st) == 0)
      db.stamp_ = {true, static_cast<std::uint64_t>(st.st_dev), static_cast<std::uint64_t>(st.st_ino),
                   static_cast<std::uint64_t>(st.st_size),
                   static_cast<std::int64_t>(st.st_mtim.tv_sec) * 1'000'000'000 + st.st_mtim.tv_nsec};
  }
  int found = 0;
  try {
    found = read_user_version(raw, path);
    db.verify_unchanged();
  } catch (const DbError& e) {
    throw DbError(fmt::format("{} (is it an SQLite database?)", e.what()));
  }
  if (found > kLatestVersion)
    throw DbError(fmt::format(
        "results database {}: schema version {} is newer than this rig knows ({}); use a newer rig", path, found,
        kLatestVersion));
  if (found == kLatestVersion) return db;
  if (found < 1)
    throw rig::InputError("--db", std::nullopt, path, "an SQLite file without the results schema (user_version 0)");
  // An older schema: migrate a private copy in memory, so the file stays as it is.
  struct stat st {};
  if (::stat(path.c_str(), &st) == 0 && static_cast<std::uint64_t>(st.st_size) > kMaxInMemoryMigrationBytes)
    throw rig::InputError("--db", std::nullopt, path,
                          fmt::format("schema version {} is older than this rig's {}, and at {} MiB too large to migrate "
                                      "in memory for a read-only command (limit {} MiB); any writing command (rig run) "
                                      "migrates it in place",
                                      found, kLatestVersion, st.st_size >> 20, kMaxInMemoryMigrationBytes >> 20));
  sqlite3* mem = nullptr;
  if (sqlite3_open_v2(":memory:", &mem, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE | SQLITE_OPEN_NOMUTEX, nullptr) !=
      SQLITE_OK) {
    sqlite3_close(mem);
    throw DbError(fmt::format("results database {}: cannot open an in-memory copy", path));
  }
  sqlite3_backup* copy = sqlite3_backup_init(mem, "main", raw, "main");
  const int step = copy ? sqlite3_backup_step(copy, -1) : SQLITE_ERROR;
  const int fin = copy ? sqlite3_backup_finish(copy) : SQLITE_ERROR;
  if (step != SQLITE_DONE || fin != SQLITE_OK) {
    const std::string msg = sqlite3_errmsg(mem);
    sqlite3_close(mem);
    throw DbError(fmt::format("results database {}: copying it into memory to migrate: {}", path, msg));
  }
  db.verify_unchanged();
  sqlite3_close_v2(db.db_);
  db.db_ = mem;
  db.stamp_.set = false;
  exec(mem, path, "PRAGMA foreign_keys = ON");
  db.migrate(kLatestVersion);
  return db;
}

void ResultsDb::verify_unchanged() const {
  if (!stamp_.set) return;
  struct stat st {};
  const bool same = ::stat(path_.c_str(), &st) == 0 && static_cast<std::uint64_t>(st.st_dev) == stamp_.dev &&
                    static_cast<std::uint64_t>(st.st_ino) == stamp_.ino &&
                    static_cast<std::uint64_t>(st.st_size) == stamp_.size &&
                    static_cast<std::int64_t>(st.st_mtim.tv_sec) * 1'000'000'000 + st.st_mtim.tv_nsec == stamp_.mtime_ns;
  if (!same)
    throw DbError(fmt::format("results database {}: changed while it was read without locks (a writer started "
                              "meanwhile); run the command again",
                              path_));
}

ResultsDb::ResultsDb(ResultsDb&& o) noexcept
    : db_(o.db_), path_(std::move(o.path_)), read_only_(o.read_only_), stamp_(o.stamp_) {
  o.db_ = nullptr;
}
ResultsDb& ResultsDb::operator=(ResultsDb&& o) noexcept {
  if (this != &o) {
    sqlite3_close_v2(db_);
    db_ = o.db_;
    path_ = std::move(o.path_);
    read_only_ = o.read_only_;
    stamp_ = o.stamp_;
    o.db_ = nullptr;
  }
  return *this;
}
ResultsDb::~ResultsDb() { sqlite3_close_v2(db_); }

int ResultsDb::latest_schema_version() { return kLatestVersion; }
int ResultsDb::schema_version() { return read_user_version(db_, path_); }

void ResultsDb::migrate(int target_version) {
  if (read_user_version(db_, path_) >= target_version) return;
  WriteTxn txn(db_, path_);
  const int current = read_user_version(db_, path_);  // another process may have migrated meanwhile
  if (current > kLatestVersion)
    throw DbError(fmt::format("results database {}: schema version {} is newer than this rig knows ({})", path_,
                              current, kLatestVersion));
  for (int v = current + 1; v <= target_version; ++v) {
    const Migration& m = kMigrations[v - 1];
    exec(db_, path_, m.sql, fmt::format("migration to version {} ({})", v, m.description));
    if (m.convert) m.convert(db_, path_);
    Stmt st(db_, path_, "INSERT INTO schema_migrations (version, description, applied_at) VALUES (?, ?, ?)");
    st.bind(1, static_cast<std::int64_t>(v)).bind(2, std::string(m.description)).bind(3, utc_now_iso8601()).run();
    exec(db_, path_, fmt::format("PRAGMA user_version = {}", v));
  }
  txn.commit();
}

std::int64_t ResultsDb::upsert_board(const BoardInfo& b) {
  WriteTxn txn(db_, path_);
  const std::string now = utc_now_iso8601();
  Stmt st(db_, path_,
          "INSERT INTO boards (board_id, fw_version, float_format, first_seen, last_seen) VALUES (?, ?, ?, ?, ?) "
          "ON CONFLICT (board_id, fw_version, float_format) DO UPDATE SET last_seen = excluded.last_seen "
          "RETURNING id");
  st.bind(1, static_cast<std::int64_t>(b.board_id)).bind(2, static_cast<std::int64_t>(b.fw_version));
  st.bind(3, b.float_format).bind(4, now).bind(5, now);
  if (!st.step()) throw DbError(fmt::format("results database {}: upsert board returned no id", path_));
  const std::int64_t id = st.i64(0);
  st.run();
  txn.commit();
  return id;
}

std::int64_t ResultsDb::upsert_scenario(const std::string& name, const std::string& file_path,
                                        const std::string& content) {
  rig::require_utf8(name, path_, "scenario name");
  rig::require_utf8(content, file_path, "scenario text");
  const std::string sha = rig::sha256_hex(content);
  WriteTxn txn(db_, path_);
  Stmt st(db_, path_,
          "INSERT INTO scenarios (name, file_path, sha256, content, first_seen) VALUES (?, ?, ?, ?, ?) "
          "ON CONFLICT (name, sha256) DO UPDATE SET name = excluded.name RETURNING id");
  st.bind(1, name).bind(2, stored_text(file_path)).bind(3, sha).bind(4, content).bind(5, utc_now_iso8601());
  if (!st.step()) throw DbError(fmt::format("results database {}: upsert scenario returned no id", path_));
  const std::int64_t id = st.i64(0);
  st.run();
  txn.commit();
  return id;
}

std::int64_t ResultsDb::begin_run(const RunInfo& info) {
  // Text a user gave is refused when it is not UTF-8 (it could not be shown or exported as it is).
  rig::require_utf8(info.operator_name, path_, "operator");
  rig::require_utf8(info.port, path_, "port");
  rig::require_utf8(info.rig_version, path_, "rig_version");
  WriteTxn txn(db_, path_);
  Stmt st(db_, path_,
          "INSERT INTO runs (scenario_id, board_id, started_at, host, operator, rig_version, port, status, "
          "writer_pid, seed, dut, station, operator_source, recorded_schema) "
          "VALUES (?, ?, ?, ?, ?, ?, ?, 'running', ?, ?, ?, ?, ?, ?)");
  st.bind(1, info.scenario_ref).bind(2, info.board_ref).bind(3, utc_now_iso8601()).bind(4, stored_text(this_host()));
  st.bind(5, stored_text(info.operator_name)).bind(6, info.rig_version).bind(7, stored_text(info.port));
  st.bind(8, static_cast<std::int64_t>(::getpid())).bind(9, info.seed);
  st.bind(10, stored_text(info.dut)).bind(11, stored_text(info.station)).bind(12, info.operator_source);
  st.bind(13, static_cast<std::int64_t>(kLatestVersion));  // the column's default is the version that added it
  st.run();
  const std::int64_t id = sqlite3_last_insert_rowid(db_);
  txn.commit();
  return id;
}

void ResultsDb::add_metric(std::int64_t run_id, const Metric& metric) {
  WriteTxn txn(db_, path_);
  check_run_running(db_, path_, run_id);
  insert_metric(db_, path_, run_id, metric);
  txn.commit();
}

void ResultsDb::add_stream(std::int64_t run_id, const Stream& stream) {
  WriteTxn txn(db_, path_);
  check_run_running(db_, path_, run_id);
  insert_stream(db_, path_, run_id, stream);
  txn.commit();
}

void ResultsDb::finish_run(std::int64_t run_id, const RunResult& result) { finish_run(run_id, result, {}); }

void ResultsDb::finish_run(std::int64_t run_id, const RunResult& result, std::span<const Stream> streams) {
  if (result.status != RunStatus::kPassed && result.status != RunStatus::kFailed)
    throw std::invalid_argument("finish_run: the final status is 'passed' or 'failed' (abort_run for 'aborted')");
  const auto failing = std::count_if(result.criteria.begin(), result.criteria.end(),
                                     [](const CriterionRecord& c) { return !c.pass; });
  if (result.status == RunStatus::kPassed && (result.criteria.empty() || failing > 0))
    throw std::invalid_argument(fmt::format("finish_run: run {} cannot pass with {} criteria, {} failing", run_id,
                                            result.criteria.size(), failing));
  if (result.status == RunStatus::kFailed && failing == 0)
    throw std::invalid_argument(fmt::format("finish_run: run {} cannot fail with no failing criterion", run_id));
  WriteTxn txn(db_, path_);
  check_run_running(db_, path_, run_id);
  for (const auto& m : result.metrics) insert_metric(db_, path_, run_id, m);
  for (const auto& c : result.criteria) insert_criterion(db_, path_, run_id, c);
  for (const auto& s : result.streams) insert_stream(db_, path_, run_id, s);
  for (const auto& s : streams) insert_stream(db_, path_, run_id, s);
  Stmt st(db_, path_,
          "UPDATE runs SET status = ?, reason = ?, ended_at = ?, sample_count = ?, link_stats = ?, signal_unit = ?, "
          "segments = ?, duration_s = ? WHERE id = ? AND status = 'running'");
  st.bind(1, to_string(result.status)).bind(2, stored_text(result.reason)).bind(3, utc_now_iso8601()).bind(4, result.sample_count);
  if (result.link_stats.is_null()) st.bind_null(5); else st.bind(5, json_text(result.link_stats));
  st.bind(6, result.signal_unit);
  if (result.segments.is_null()) st.bind_null(7); else st.bind(7, json_text(result.segments));
  st.bind(8, result.duration_s).bind(9, run_id).run();
  txn.commit();
}

void ResultsDb::abort_run(std::int64_t run_id, const std::string& reason, const std::string& phase,
                          const std::string& error_kind, std::optional<double> duration_s) {
  WriteTxn txn(db_, path_);
  check_run_running(db_, path_, run_id);
  Stmt st(db_, path_,
          "UPDATE runs SET status = 'aborted', reason = ?, ended_at = ?, failed_phase = ?, error_kind = ?, "
          "duration_s = ? WHERE id = ? AND status = 'running'");
  st.bind(1, stored_text(reason)).bind(2, utc_now_iso8601());
  if (phase.empty()) st.bind_null(3); else st.bind(3, phase);
  if (error_kind.empty()) st.bind_null(4); else st.bind(4, error_kind);
  st.bind(5, duration_s).bind(6, run_id).run();
  txn.commit();
}

namespace {
// The recovery rule (docs/database.md "Recovery at open"): why a 'running' run is abandoned, or
// nothing when its writer may still be at work.
std::optional<std::string> abandoned_because(std::int64_t pid, const std::string& host, const std::string& started_at) {
  if (host == this_host()) {
    if (!pid_alive(pid)) return fmt::format("recovered: writer process {} died", pid);
    return std::nullopt;
  }
  const auto stale_before = std::chrono::system_clock::now() - std::chrono::hours(kStaleRunningHours);
  const std::time_t t = std::chrono::system_clock::to_time_t(stale_before);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char cutoff[32];
  std::strftime(cutoff, sizeof cutoff, "%Y-%m-%dT%H:%M:%S", &tm);
  if (started_at < cutoff)
    return fmt::format("recovered: stale, writer process {} on host {} still running after {} h", pid, host,
                       kStaleRunningHours);
  return std::nullopt;
}
}  // namespace

std::vector<std::int64_t> ResultsDb::recover() {
  if (read_only_) return {};
  struct Candidate {
    std::int64_t id, pid;
    std::string host, started_at;
  };
  std::vector<Candidate> running;
  {
    Stmt st(db_, path_, "SELECT id, writer_pid, host, started_at FROM runs WHERE status = 'running'");
    while (st.step()) running.push_back({st.i64(0), st.i64(1), st.text(2), st.text(3)});
  }
  if (running.empty()) return {};
  std::vector<std::pair<std::int64_t, std::string>> to_abort;
  for (const auto& c : running)
    if (auto why = abandoned_because(c.pid, c.host, c.started_at)) to_abort.emplace_back(c.id, *why);
  std::vector<std::int64_t> touched;
  if (to_abort.empty()) return touched;
  WriteTxn txn(db_, path_);
  for (const auto& [id, reason] : to_abort) {
    Stmt st(db_, path_,
            "UPDATE runs SET status = 'aborted', reason = ?, ended_at = ? WHERE id = ? AND status = 'running'");
    st.bind(1, reason).bind(2, utc_now_iso8601()).bind(3, id).run();
    if (sqlite3_changes(db_) > 0) touched.push_back(id);
  }
  txn.commit();
  return touched;
}

// A read-only open stores nothing, so a run whose writer is gone is shown as the next writing
// open will store it: aborted, with the recovery's reason (and no end time: none is stored).
RunRecord ResultsDb::shown(RunRecord r) const {
  if (!read_only_ || r.status != RunStatus::kRunning) return r;
  if (auto why = abandoned_because(r.writer_pid, r.host, r.started_at)) {
    r.status = RunStatus::kAborted;
    r.reason = *why + " (seen by a read-only open; stored by the next writing one)";
  }
  return r;
}

std::vector<RunRecord> ResultsDb::list_runs(const RunFilter& filter) {
  std::string sql = kRunSelect;
  sql += "WHERE (?1 IS NULL OR s.name = ?1) AND (?2 IS NULL OR r.started_at >= ?2) AND (?4 IS NULL OR r.dut = ?4) "
         "ORDER BY r.id";
  if (filter.limit) sql += " LIMIT ?3";
  Stmt st(db_, path_, sql);
  st.bind(1, filter.scenario).bind(2, filter.since).bind(4, filter.dut);
  if (filter.limit) st.bind(3, *filter.limit);
  std::vector<RunRecord> out;
  while (st.step()) out.push_back(shown(read_run(st)));
  verify_unchanged();
  return out;
}

std::optional<RunRecord> ResultsDb::get_run(std::int64_t run_id) {
  Stmt st(db_, path_, std::string(kRunSelect) + "WHERE r.id = ?");
  st.bind(1, run_id);
  if (!st.step()) return std::nullopt;
  RunRecord r = shown(read_run(st));
  verify_unchanged();
  return r;
}

std::vector<Metric> ResultsDb::get_metrics(std::int64_t run_id) {
  Stmt st(db_, path_, "SELECT name, value, unit, grp, detail FROM metrics WHERE run_id = ? ORDER BY id");
  st.bind(1, run_id);
  std::vector<Metric> out;
  while (st.step()) {
    Metric m;
    m.name = st.text(0);
    m.value = st.real(1);
    m.unit = st.text(2);
    m.group = st.text(3);
    if (!st.is_null(4)) m.detail = stored_json(st.text(4));
    out.push_back(std::move(m));
  }
  verify_unchanged();
  return out;
}

std::vector<CriterionRecord> ResultsDb::get_criteria(std::int64_t run_id) {
  Stmt st(db_, path_,
          "SELECT metric, grp, comparison, limit_lo, limit_hi, value, unit, pass, marginal, keys, origin, marginal_band "
          "FROM criteria "
          "WHERE run_id = ? ORDER BY id");
  st.bind(1, run_id);
  std::vector<CriterionRecord> out;
  while (st.step()) {
    CriterionRecord c;
    c.metric = st.text(0);
    c.group = st.text(1);
    c.comparison = st.text(2);
    if (!st.is_null(3)) c.lower = st.real(3);
    if (!st.is_null(4)) c.upper = st.real(4);
    c.value = st.real(5);
    c.unit = st.text(6);
    c.pass = st.i64(7) != 0;
    c.marginal = st.i64(8) != 0;
    c.keys = st.text(9);
    c.origin = st.text(10);
    c.marginal_band = st.real(11);
    out.push_back(std::move(c));
  }
  verify_unchanged();
  return out;
}

std::vector<StreamInfo> ResultsDb::list_streams(std::int64_t run_id) {
  Stmt st(db_, path_,
          "SELECT kind, encoding, sample_count, rate_hz, length(data) FROM streams WHERE run_id = ? ORDER BY id");
  st.bind(1, run_id);
  std::vector<StreamInfo> out;
  while (st.step())
    out.push_back({stream_kind_from_string(st.text(0)), encoding_from_string(st.text(1)), st.i64(2), st.real(3),
                   st.i64(4)});
  verify_unchanged();
  return out;
}

Stream ResultsDb::get_stream_raw(std::int64_t run_id, StreamKind kind) {
  Stmt st(db_, path_,
          "SELECT encoding, compression, sample_count, rate_hz, raw_bytes, crc32, data FROM streams "
          "WHERE run_id = ? AND kind = ?");
  st.bind(1, run_id).bind(2, to_string(kind));
  if (!st.step())
    throw DbError(fmt::format("results database {}: run {} has no '{}' stream", path_, run_id, to_string(kind)));
  Stream s;
  s.kind = kind;
  s.encoding = encoding_from_string(st.text(0));
  const std::string where = fmt::format("results database {}: run {} stream '{}'", path_, run_id, to_string(kind));
  if (st.text(1) != "zlib") throw DbError(where + ": unknown compression '" + st.text(1) + "'");
  const std::int64_t count = st.i64(2);
  s.rate_hz = st.real(3);
  const std::int64_t raw_bytes = st.i64(4);
  const auto crc = static_cast<std::uint32_t>(st.i64(5));
  const auto* packed = static_cast<const unsigned char*>(sqlite3_column_blob(st.handle(), 6));
  const auto packed_size = static_cast<std::size_t>(sqlite3_column_bytes(st.handle(), 6));
  const std::size_t width = sample_width(s.encoding);
  if (count < 0 || count > kMaxStoredSamples || raw_bytes != count * static_cast<std::int64_t>(width))
    throw DbError(fmt::format("{}: corrupt: {} bytes recorded for {} samples", where, raw_bytes, count));
  std::vector<unsigned char> payload(static_cast<std::size_t>(raw_bytes));
  uLongf len = static_cast<uLongf>(payload.size());
  const int zrc = packed ? uncompress(payload.data(), &len, packed, static_cast<uLong>(packed_size)) : Z_DATA_ERROR;
  if (zrc != Z_OK || len != payload.size())
    throw DbError(fmt::format("{}: corrupt: zlib could not restore {} bytes (zlib code {})", where, raw_bytes, zrc));
  if (crc32_of(payload.data(), payload.size()) != crc) throw DbError(where + ": corrupt: CRC-32 mismatch");
  const auto n = static_cast<std::size_t>(count);
  if (s.encoding == StreamEncoding::kC3x32) {
    s.words.resize(n);
    for (std::size_t i = 0; i < n; ++i) s.words[i] = get_u32(&payload[4 * i]);
  } else if (s.encoding == StreamEncoding::kF32) {
    s.values.resize(n);
    for (std::size_t i = 0; i < n; ++i) {
      const std::uint32_t bits = get_u32(&payload[4 * i]);
      float f;
      std::memcpy(&f, &bits, 4);
      s.values[i] = f;
    }
  } else {
    s.values.resize(n);
    for (std::size_t i = 0; i < n; ++i) {
      const std::uint64_t bits = get_u64(&payload[8 * i]);
      std::memcpy(&s.values[i], &bits, 8);
    }
  }
  verify_unchanged();
  return s;
}

std::vector<double> ResultsDb::get_stream(std::int64_t run_id, StreamKind kind) {
  Stream s = get_stream_raw(run_id, kind);
  if (s.encoding != StreamEncoding::kC3x32) return std::move(s.values);
  std::vector<double> out(s.words.size());
  for (std::size_t i = 0; i < out.size(); ++i) out[i] = c3x_word_to_double(s.words[i]);
  return out;
}

}  // namespace rig::db
