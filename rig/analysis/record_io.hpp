// Drift records in: CSV text or raw little-endian float32/float64 samples. The boundary of the
// analysis module: everything here throws rig::InputError (file, line, field, reason) on bad
// input; nothing is skipped silently.
//
// CSV: fields separated by ';', ',', tab or runs of spaces — detected on the first non-comment
// line in that order of preference (a ';' anywhere outside quotes means ';'). RFC 4180 quoting:
// a field in double quotes may hold delimiters, line ends and "" (a quote). Records end at LF,
// CR or CRLF. A UTF-8 byte-order mark is skipped. Lines starting with '#' are comments; blank
// lines are allowed only at the end. The first line is a header when any of its fields is not
// a number. Every line must have the header's (or first line's) field count.
// The time column: the one whose header is time, t or timestamp, bare or with a seconds unit
// (time_s, t_s, "time, s", "Time [s]", any case); else, with no header and exactly two columns,
// column 0; else the first column that increases strictly at a regular step (not one named like
// an index: index, sample, n, ...; not one that disagrees with an explicit rate). The value
// column is `column` (0-based index or header name), else the first column that is not time.
// Only the value and time columns must be numbers (others may hold anything).
//
// Sample rate: an explicit rate_hz, or 1 / median(dt) of the time column (to 12 significant digits). Time must increase
// strictly; spacing is refused as irregular when any dt differs from the median by more than
// max_dt_deviation (relative, default 0.5: a dropped sample, dt = 2 median, is refused). When both
// are given they must agree within 1 %.
#pragma once

#include <cstddef>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace rig::analysis {

enum class RecordFormat { kAuto, kCsv, kF32, kF64 };  // kAuto: .f32 / .f64 extension, else CSV

struct ReadOptions {
  RecordFormat format = RecordFormat::kAuto;
  std::optional<std::string> column;  // CSV value column: 0-based index or header name
  std::optional<double> rate_hz;      // required for raw formats and CSV without a time column
  std::size_t min_samples = 2;
  double max_dt_deviation = 0.5;
};

struct Record {
  std::vector<double> values;
  double rate_hz = 0.0;
  std::string source;                        // the path read
  std::string column;                        // CSV value column's header name, or "#<index>"
  std::string sha256;                        // of the file's bytes, lower-case hex
  std::optional<std::vector<double>> time_s; // the time column, when the file had one
  std::string time_column;                   // its header name or "#<index>"
  std::string time_rule;                     // how it was recognised: "name", "first of two unnamed
                                             //   columns", "strictly increasing at a regular step"
};

Record read_record(const std::string& path, const ReadOptions& options = {});

// Parses CSV text already in memory (`source` names it in errors). sha256 is left empty.
Record parse_csv_record(std::string_view text, const std::string& source, const ReadOptions& options = {});

// SHA-256 of a file's bytes, lower-case hex (throws InputError when unreadable).
std::string sha256_file(const std::string& path);

// Parses "csv", "f32", "f64", "auto"; throws InputError naming `source` otherwise.
RecordFormat parse_record_format(const std::string& text, const std::string& source = "--format");
// What kAuto means for `path`: the extension .f32 or .f64 (either case) a raw record, anything
// else CSV; other formats as given. read_record, `rig allan` and a scenario's replay source use it.
RecordFormat resolve_record_format(const std::string& path, RecordFormat format);
// Bytes per sample of a raw record (4 for f32, 8 for f64); 0 for CSV and kAuto.
std::size_t raw_sample_bytes(RecordFormat format) noexcept;
// "csv", "f32", "f64", "auto".
const char* to_string(RecordFormat format) noexcept;

// Writes values as raw little-endian float32 or float64 (throws InputError when unwritable).
void write_raw_record(const std::string& path, const std::vector<double>& values, RecordFormat format);

}  // namespace rig::analysis
