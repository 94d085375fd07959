#include "rig/analysis/record_io.hpp"

#include <algorithm>
#include <bit>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <system_error>

#include <fmt/format.h>
#include <openssl/evp.h>

#include "rig/analysis/stats.hpp"
#include "rig/support/errors.hpp"
#include "rig/support/input_limits.hpp"
#include "rig/support/text.hpp"

namespace rig::analysis {
namespace {

std::string read_file_bytes(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) throw InputError(path, "file not found");
  if (std::filesystem::is_directory(path, ec)) throw InputError(path, "is a directory, not a file");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path, fmt::format("cannot open: {}", std::strerror(errno)));
  // One read of the whole file (an istreambuf_iterator copy goes a character at a time: ~4x
  // slower on a 15 MB record); a file still growing is read to its end in further chunks.
  std::string bytes;
  const auto size = std::filesystem::file_size(path, ec);
  if (!ec) bytes.resize(static_cast<std::size_t>(size));
  in.read(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  bytes.resize(static_cast<std::size_t>(in.gcount()));
  if (in.bad()) throw InputError(path, "read error");
  if (!in.eof()) {
    char chunk[65536];
    while (in.read(chunk, sizeof chunk) || in.gcount() > 0) bytes.append(chunk, static_cast<std::size_t>(in.gcount()));
    if (in.bad()) throw InputError(path, "read error");
  }
  return bytes;
}

std::string sha256_hex(std::string_view bytes) {
  unsigned char digest[EVP_MAX_MD_SIZE];
  unsigned int length = 0;
  if (EVP_Digest(bytes.data(), bytes.size(), digest, &length, EVP_sha256(), nullptr) != 1)
    throw std::runtime_error("SHA-256 computation failed (OpenSSL)");
  std::string hex;
  hex.reserve(2 * length);
  for (unsigned int i = 0; i < length; ++i) hex += fmt::format("{:02x}", digest[i]);
  return hex;
}

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t' || s.front() == '\r')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r')) s.remove_suffix(1);
  return s;
}

std::string_view unquote(std::string_view s) {
  s = trim(s);
  if (s.size() >= 2 && ((s.front() == '"' && s.back() == '"') || (s.front() == '\'' && s.back() == '\'')))
    s = s.substr(1, s.size() - 2);
  return s;
}

// Parses the whole field as a double; false when it is not a number. NaN/Inf parse (checked later).
bool parse_number(std::string_view field, double& out) {
  field = trim(field);
  if (!field.empty() && field.front() == '+') field.remove_prefix(1);
  if (field.empty()) return false;
  const char* end = field.data() + field.size();
  const auto [ptr, ec] = std::from_chars(field.data(), end, out);
  if (ec == std::errc::result_out_of_range) {
    out = std::numeric_limits<double>::infinity();  // refused below as "not finite"
    return ptr == end;
  }
  return ec == std::errc() && ptr == end;
}

enum class Delimiter : char { kSemicolon = ';', kComma = ',', kTab = '\t', kSpace = ' ' };

Delimiter detect_delimiter(std::string_view line) {
  if (line.find(';') != std::string_view::npos) return Delimiter::kSemicolon;
  if (line.find(',') != std::string_view::npos) return Delimiter::kComma;
  if (line.find('\t') != std::string_view::npos) return Delimiter::kTab;
  return Delimiter::kSpace;
}

const char* delimiter_name(Delimiter d) {
  switch (d) {
    case Delimiter::kSemicolon: return "';'";
    case Delimiter::kComma: return "','";
    case Delimiter::kTab: return "tab";
    case Delimiter::kSpace: return "spaces";
  }
  return "?";
}

std::string lower(std::string_view s) {
  std::string out(s);
  for (auto& ch : out) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
  return out;
}

bool is_time_name(std::string_view name) {
  const std::string n = lower(unquote(name));
  return n == "time" || n == "time_s" || n == "t" || n == "t_s" || n == "timestamp";
}

bool all_digits(std::string_view s) {
  return !s.empty() && std::all_of(s.begin(), s.end(), [](char ch) { return ch >= '0' && ch <= '9'; });
}

void check_rate(const std::optional<double>& rate_hz, const std::string& source) {
  if (rate_hz && !(std::isfinite(*rate_hz) && *rate_hz > 0.0))
    throw InputError(source, std::nullopt, "rate_hz", fmt::format("sample rate must be positive and finite, got {}", *rate_hz));
}

// ---- CSV text: records, fields, quoting -------------------------------------------------------
// RFC 4180 quoting (a field in double quotes may hold delimiters, line ends and "" for a quote);
// records end at LF, CR or CRLF outside quotes. Why not Debian's libcsv: it has no comment
// lines and no whitespace-run delimiter, and its callbacks carry no line numbers, which every
// error message here names; the state machine below is what the reader needs and no more.

// The raw text of the next record from `pos`, its terminator consumed; `lines` counts the
// physical lines it spans (a quoted field may hold line ends). False at the end of the text.
bool next_record(std::string_view text, std::size_t& pos, std::string_view& record, std::size_t& lines,
                 bool& unterminated_quote) {
  if (pos >= text.size()) return false;
  const std::size_t start = pos;
  lines = 1;
  unterminated_quote = false;
  // Fast path, the common line: up to the next LF (memchr), no quote and no CR before it.
  {
    const void* nl = std::memchr(text.data() + pos, '\n', text.size() - pos);
    const std::size_t end = nl ? static_cast<std::size_t>(static_cast<const char*>(nl) - text.data()) : text.size();
    const std::size_t len = end - pos;
    if (!std::memchr(text.data() + pos, '"', len) && !std::memchr(text.data() + pos, '\r', len)) {
      record = text.substr(start, len);
      pos = end + 1;
      return true;
    }
  }
  bool quoted = false;
  std::size_t i = pos;
  for (; i < text.size(); ++i) {
    const char c = text[i];
    if (c == '"') {
      quoted = !quoted;  // "" inside a quoted field toggles twice: still inside
    } else if (!quoted && (c == '\n' || c == '\r')) {
      break;
    } else if (quoted && (c == '\n' || (c == '\r' && !(i + 1 < text.size() && text[i + 1] == '\n')))) {
      ++lines;
    }
  }
  unterminated_quote = quoted;
  record = text.substr(start, i - start);
  if (i < text.size() && text[i] == '\r' && i + 1 < text.size() && text[i + 1] == '\n') ++i;
  pos = i + 1;
  return true;
}

// Splits a record into fields. Unquoted fields are trimmed of spaces/tabs; a quoted field is
// its content with "" unescaped (kept in `storage`). The space delimiter is a run of blanks.
void split(std::string_view line, Delimiter d, std::vector<std::string_view>& fields, std::vector<std::string>& storage) {
  fields.clear();
  storage.clear();
  if (line.find('"') == std::string_view::npos) {
    if (d == Delimiter::kSpace) {
      std::size_t i = 0;
      while (i < line.size()) {
        while (i < line.size() && (line[i] == ' ' || line[i] == '\t')) ++i;
        if (i >= line.size()) break;
        const std::size_t start = i;
        while (i < line.size() && line[i] != ' ' && line[i] != '\t') ++i;
        fields.push_back(line.substr(start, i - start));
      }
      return;
    }
    const char c = static_cast<char>(d);
    std::size_t start = 0;
    for (;;) {
      const std::size_t pos = line.find(c, start);
      if (pos == std::string_view::npos) {
        fields.push_back(trim(line.substr(start)));
        return;
      }
      fields.push_back(trim(line.substr(start, pos - start)));
      start = pos + 1;
    }
  }
  // Quoted fields present: a small state machine. Field boundaries are recorded as (quoted,
  // begin, end) first and turned into views after, so storage may grow meanwhile.
  struct Span { bool quoted; std::size_t begin, end; };
  std::vector<Span> spans;
  const bool blanks = d == Delimiter::kSpace;
  const char delim = static_cast<char>(d);
  std::size_t i = 0;
  auto is_blank = [](char ch) { return ch == ' ' || ch == '\t'; };
  while (true) {
    while (i < line.size() && is_blank(line[i]) && !(d == Delimiter::kTab && line[i] == '\t')) ++i;
    if (blanks && i >= line.size()) break;
    if (i < line.size() && line[i] == '"') {
      std::string content;
      ++i;
      while (i < line.size()) {
        if (line[i] == '"') {
          if (i + 1 < line.size() && line[i + 1] == '"') { content += '"'; i += 2; continue; }
          ++i;
          break;
        }
        content += line[i++];
      }
      storage.push_back(std::move(content));
      spans.push_back({true, storage.size() - 1, 0});
      while (i < line.size() && is_blank(line[i]) && !(d == Delimiter::kTab && line[i] == '\t')) ++i;
    } else {
      const std::size_t start = i;
      if (blanks) {
        while (i < line.size() && !is_blank(line[i])) ++i;
      } else {
        while (i < line.size() && line[i] != delim) ++i;
      }
      spans.push_back({false, start, i});
    }
    if (i >= line.size()) break;
    if (blanks) continue;
    if (line[i] == delim) {
      ++i;
      if (i >= line.size()) { spans.push_back({false, i, i}); break; }
    } else {
      // Text after a closing quote: keep it with the field's content (lenient, like most readers).
      const std::size_t start = i;
      while (i < line.size() && line[i] != delim) ++i;
      storage.back() += std::string(line.substr(start, i - start));
    }
  }
  for (const auto& sp : spans)
    fields.push_back(sp.quoted ? std::string_view(storage[sp.begin]) : trim(line.substr(sp.begin, sp.end - sp.begin)));
}

// Delimiter of the first record, looking only outside quotes.
Delimiter detect_delimiter_outside_quotes(std::string_view line) {
  std::string outside;
  bool quoted = false;
  for (char c : line) {
    if (c == '"') quoted = !quoted;
    else if (!quoted) outside += c;
  }
  return detect_delimiter(outside);
}

// A header name that means time: time, t, timestamp, optionally with a unit ("time_s",
// "time, s", "Time [s]", "t (s)", "timestamp_ms" is NOT seconds and so not taken).
bool is_time_name_with_unit(std::string_view name) {
  std::string n = lower(trim(name));
  if (is_time_name(n)) return true;
  for (const std::string base : {"time", "t", "timestamp"}) {
    if (n.size() <= base.size() || n.compare(0, base.size(), base) != 0) continue;
    std::string rest = n.substr(base.size());
    std::string unit;
    for (char c : rest)
      if (std::isalpha(static_cast<unsigned char>(c))) unit += c;
    const bool separator = rest[0] == '_' || rest[0] == ',' || rest[0] == ' ' || rest[0] == '(' || rest[0] == '[' || rest[0] == '/';
    if (separator && (unit == "s" || unit == "sec" || unit == "seconds")) return true;
  }
  return false;
}

bool is_index_name(std::string_view name) {
  const std::string n = lower(trim(name));
  return n == "index" || n == "idx" || n == "sample" || n == "samples" || n == "n" || n == "i" || n == "k" ||
         n == "count" || n == "counter" || n == "seq" || n == "row";
}

struct Column {
  std::vector<double> values;
  bool increasing = true;          // strictly increasing so far
  bool skipped = false;            // stopped parsing: neither signal nor time
  std::size_t bad_line = 0;       // first line whose field is not a number (0: none)
  std::string bad_text;
  std::size_t nonfinite_line = 0;  // first NaN/Inf
  std::string nonfinite_text;
};

// The caps of rig/support/input_limits.hpp, before anything is read: a regular file within the
// size limit, and for raw formats within the sample limit (CSV rows are counted as they are read).
void check_record_limits(const std::string& path, RecordFormat format) {
  const std::uint64_t bytes = rig::check_input_file(path, rig::kMaxRecordFileBytes, "record file");
  const std::uint64_t width = raw_sample_bytes(format);
  if (width && bytes / width > rig::kMaxRecordSamples)
    throw InputError(path, fmt::format("{} samples: more than the limit of {} samples in a record", bytes / width,
                                       rig::kMaxRecordSamples));
}

}  // namespace

RecordFormat resolve_record_format(const std::string& path, RecordFormat format) {
  if (format != RecordFormat::kAuto) return format;
  const std::string ext = lower(std::filesystem::path(path).extension().string());
  return ext == ".f32" ? RecordFormat::kF32 : ext == ".f64" ? RecordFormat::kF64 : RecordFormat::kCsv;
}

std::size_t raw_sample_bytes(RecordFormat format) noexcept {
  return format == RecordFormat::kF32 ? 4 : format == RecordFormat::kF64 ? 8 : 0;
}

const char* to_string(RecordFormat format) noexcept {
  switch (format) {
    case RecordFormat::kCsv: return "csv";
    case RecordFormat::kF32: return "f32";
    case RecordFormat::kF64: return "f64";
    case RecordFormat::kAuto: break;
  }
  return "auto";
}

RecordFormat parse_record_format(const std::string& text, const std::string& source) {
  const std::string t = lower(text);
  if (t == "csv") return RecordFormat::kCsv;
  if (t == "f32") return RecordFormat::kF32;
  if (t == "f64") return RecordFormat::kF64;
  if (t == "auto") return RecordFormat::kAuto;
  throw InputError(source, fmt::format("unknown record format '{}' (expected csv, f32, f64 or auto)", text));
}

Record parse_csv_record(std::string_view text, const std::string& source, const ReadOptions& options) {
  check_rate(options.rate_hz, source);
  Record rec;
  rec.source = source;
  // A UTF-8 byte-order mark (Excel writes one) is not part of the first field's name.
  if (text.size() >= 3 && static_cast<unsigned char>(text[0]) == 0xEF && static_cast<unsigned char>(text[1]) == 0xBB &&
      static_cast<unsigned char>(text[2]) == 0xBF)
    text.remove_prefix(3);
  if (text.find_first_not_of(" \t\r\n") == std::string_view::npos) throw InputError(source, "empty file");

  std::vector<std::string_view> fields;
  std::vector<std::string> storage;
  Delimiter delim = Delimiter::kComma;
  bool have_layout = false;
  std::size_t ncols = 0, header_line = 0;
  std::vector<std::string> header;
  std::vector<Column> cols;
  std::vector<std::size_t> row_lines;  // line number of each row, for error messages
  std::size_t first_blank_line = 0;    // a blank line seen; an error if data follows

  // Which column the caller asked for and which is named time, as far as the header tells;
  // columns that can be neither signal nor time are not parsed past the row that shows it (the
  // whole file is read again without skipping should a skipped column turn out to be needed).
  std::optional<std::size_t> requested;
  std::size_t named_time = static_cast<std::size_t>(-1);
  auto resolve_names = [&] {
    requested.reset();
    named_time = static_cast<std::size_t>(-1);
    if (options.column) {
      const std::string& c = *options.column;
      if (all_digits(c)) {
        const std::size_t idx = std::stoul(c);
        if (idx < ncols) requested = idx;
      } else {
        for (std::size_t i = 0; i < header.size() && !requested; ++i)
          if (header[i] == c) requested = i;
        for (std::size_t i = 0; i < header.size() && !requested; ++i)
          if (lower(header[i]) == lower(c)) requested = i;
      }
    }
    for (std::size_t i = 0; i < header.size() && ncols > 1; ++i)
      if (is_time_name_with_unit(header[i])) {
        named_time = i;
        break;
      }
    if (header.empty() && ncols == 2) named_time = 0;  // the two-unnamed-columns rule
  };
  auto parse_rows = [&](bool allow_skip) {
    have_layout = false;
    ncols = 0;
    header_line = 0;
    header.clear();
    cols.clear();
    row_lines.clear();
    first_blank_line = 0;
  std::size_t line_no = 1, pos = 0, spanned = 1;
    std::string_view raw;
    bool open_quote = false;
    for (; next_record(text, pos, raw, spanned, open_quote); line_no += spanned) {
      const std::string_view line = trim(raw);
      if (line.empty()) {
        if (first_blank_line == 0) first_blank_line = line_no;
        continue;
      }
      if (line.front() == '#') continue;
      if (open_quote) throw InputError(source, line_no, "", "a quoted field is not closed before the end of the file");
      if (first_blank_line != 0)
        throw InputError(source, first_blank_line, "", "blank line inside the data (blank lines are allowed only at the end)");
      if (!have_layout) delim = detect_delimiter_outside_quotes(line);
      split(line, delim, fields, storage);
      if (!have_layout) {
        have_layout = true;
        ncols = fields.size();
        cols.assign(ncols, Column{});
        resolve_names();
        bool numeric = true;
        double dummy = 0.0;
        for (auto f : fields) numeric = numeric && parse_number(f, dummy);
        if (!numeric) {
          for (auto f : fields) header.emplace_back(unquote(f));
          header_line = line_no;
          resolve_names();
          continue;
        }
        header_line = line_no;
      }
      if (fields.size() != ncols)
        throw InputError(source, line_no, "", fmt::format("expected {} fields separated by {}, found {}", ncols, delimiter_name(delim), fields.size()));
      // The first column that is numeric and no longer increasing: the default value column
      // (a column still increasing may yet be the time).
      std::size_t candidate = ncols;
      if (allow_skip && !requested)
        for (std::size_t c = 0; c < ncols && candidate == ncols; ++c)
          if (!cols[c].bad_line && !cols[c].increasing && c != named_time) candidate = c;
      for (std::size_t c = 0; c < ncols; ++c) {
        Column& col = cols[c];
        if (col.bad_line || col.skipped) continue;  // not numeric, or not needed: stop parsing it
        if (allow_skip && !col.increasing && c != named_time && c != requested.value_or(ncols) &&
            (requested || c != candidate)) {
          // Neither the signal nor the time: the rest of the column is never looked at.
          col.skipped = true;
          col.values.clear();
          col.values.shrink_to_fit();
          continue;
        }
        double v = 0.0;
        if (!parse_number(fields[c], v)) {
          col.bad_line = line_no;
          col.bad_text = std::string(fields[c]);
          continue;
        }
        if (!std::isfinite(v) && col.nonfinite_line == 0) {
          col.nonfinite_line = line_no;
          col.nonfinite_text = std::string(fields[c]);
        }
        if (!col.values.empty() && !(v > col.values.back())) col.increasing = false;
        if (col.values.size() == rig::kMaxRecordSamples)
          throw InputError(source, line_no, "", fmt::format("more than the limit of {} samples in a record", rig::kMaxRecordSamples));
        col.values.push_back(v);
      }
      row_lines.push_back(line_no);
    }
  };
  for (bool allow_skip = true;; allow_skip = false) {
    parse_rows(allow_skip);
    if (row_lines.empty()) {
      if (!have_layout) throw InputError(source, "empty file");
      throw InputError(source, "no data rows");
    }

    auto field_name = [&](std::size_t col) {
      return header.empty() ? fmt::format("column {}", col) : fmt::format("column {} {}", col, rig::excerpt(header[col]));
    };
    auto require_numeric = [&](std::size_t c) {
      const Column& col = cols[c];
      if (col.bad_line && (col.nonfinite_line == 0 || col.bad_line < col.nonfinite_line))
        throw InputError(source, col.bad_line, field_name(c), fmt::format("not a number: {}", rig::excerpt(col.bad_text)));
      if (col.nonfinite_line)
        throw InputError(source, col.nonfinite_line, field_name(c), fmt::format("NaN or Inf not allowed: {}", rig::excerpt(col.nonfinite_text)));
    };

    // The value column the user asked for, if any.
    constexpr std::size_t kNone = static_cast<std::size_t>(-1);
    std::optional<std::size_t> value_col;
    std::size_t time_col = kNone;
    if (options.column) {
      const std::string& c = *options.column;
      if (all_digits(c)) {
        const std::size_t idx = std::stoul(c);
        if (idx >= ncols)
          throw InputError(source, header_line, "column", fmt::format("column index {} out of range: the file has {} columns", idx, ncols));
        value_col = idx;
      } else {
        if (header.empty())
          throw InputError(source, header_line, "column", fmt::format("column '{}' asked by name but the file has no header", c));
        for (std::size_t i = 0; i < ncols && !value_col; ++i)
          if (header[i] == c) value_col = i;
        for (std::size_t i = 0; i < ncols && !value_col; ++i)
          if (lower(header[i]) == lower(c)) value_col = i;
        if (!value_col) {
          std::string names;
          for (std::size_t i = 0; i < header.size() && i < 8; ++i) names += (i ? ", " : "") + rig::excerpt(header[i]);
          if (header.size() > 8) names += fmt::format(", ... ({} columns)", header.size());
          throw InputError(source, header_line, "column", fmt::format("no column named '{}' (columns: {})", c, names));
        }
      }
    }

    // The time column: by name; else, without a header, column 0 of two; else the first column
    // that increases strictly at a regular step (not one named like an index).
    if (ncols > 1) {
      if (!header.empty()) {
        for (std::size_t i = 0; i < ncols && time_col == kNone; ++i)
          if (is_time_name_with_unit(header[i])) {
            time_col = i;
            rec.time_rule = "name";
          }
      } else if (ncols == 2) {
        time_col = 0;
        rec.time_rule = "first of two unnamed columns";
      }
      if (time_col != kNone && value_col && time_col == *value_col) {
        if (header.empty()) time_col = kNone;  // two unnamed columns, the user picked column 0 as values
        else throw InputError(source, header_line, "column", fmt::format("column '{}' is the time column", *options.column));
      }
      if (time_col == kNone) {
        for (std::size_t i = 0; i < ncols && time_col == kNone; ++i) {
          if ((value_col && i == *value_col) || cols[i].bad_line || cols[i].nonfinite_line) continue;
          if (!header.empty() && is_index_name(header[i])) continue;
          const auto& v = cols[i].values;
          if (v.size() < 3) continue;
          bool increasing = true;
          for (std::size_t k = 1; k < v.size() && increasing; ++k) increasing = v[k] > v[k - 1];
          if (!increasing) continue;
          std::vector<double> dt(v.size() - 1);
          for (std::size_t k = 0; k + 1 < v.size(); ++k) dt[k] = v[k + 1] - v[k];
          const double dm = median(dt);
          const bool regular = std::all_of(dt.begin(), dt.end(), [&](double d) { return std::fabs(d - dm) <= options.max_dt_deviation * dm; });
          // An explicit rate it disagrees with means this column is something else (a counter).
          const bool agrees = !options.rate_hz || std::fabs(*options.rate_hz - 1.0 / dm) <= 0.01 / dm;
          if (regular && agrees) {
            time_col = i;
            rec.time_rule = "strictly increasing at a regular step";
          }
        }
      }
    }
    // Default value column: the first numeric column that is not time (else the first non-time
    // one, whose error then says what is wrong with it).
    for (std::size_t i = 0; i < ncols && !value_col; ++i)
      if (i != time_col && cols[i].bad_line == 0) value_col = i;
    if (!value_col) value_col = time_col == 0 ? 1 : 0;
    rec.column = header.empty() ? fmt::format("#{}", *value_col) : header[*value_col];
    if ((time_col != kNone && cols[time_col].skipped) || cols[*value_col].skipped) {
      // A column skipped as neither signal nor time is needed after all (the candidate ahead of
      // it turned out not numeric further down): read the whole file again without skipping.
      continue;
    }
    if (time_col != kNone) require_numeric(time_col);
    require_numeric(*value_col);
    rec.values = std::move(cols[*value_col].values);
    if (rec.values.size() < options.min_samples)
      throw InputError(source, fmt::format("too few samples: {}, need at least {}", rec.values.size(), options.min_samples));

    if (time_col != kNone) {
      const std::size_t tc = time_col;
      std::vector<double>& times = cols[tc].values;
      rec.time_column = header.empty() ? fmt::format("#{}", tc) : header[tc];
      for (std::size_t i = 1; i < times.size(); ++i)
        if (!(times[i] > times[i - 1]))
          throw InputError(source, row_lines[i], field_name(tc),
                           fmt::format("time must increase strictly: {} after {}", times[i], times[i - 1]));
      if (times.size() < 2) throw InputError(source, "a time column needs at least 2 rows to give a sample rate");
      std::vector<double> dt(times.size() - 1);
      for (std::size_t i = 0; i + 1 < times.size(); ++i) dt[i] = times[i + 1] - times[i];
      const double dt_median = median(dt);
      for (std::size_t i = 0; i < dt.size(); ++i)
        if (std::fabs(dt[i] - dt_median) > options.max_dt_deviation * dt_median)
          throw InputError(source, row_lines[i + 1], field_name(tc),
                           fmt::format("irregular sampling: step {} s against a median step of {} s "
                                       "(tolerance {} %)", dt[i], dt_median, options.max_dt_deviation * 100.0));
      // Rounded to 12 significant digits: the decimal time column cannot resolve more, and
      // 1 / 0.01 computed from printed times should read 100 Hz, not 100.0000000000199.
      const double rate_from_time = std::stod(fmt::format("{:.12g}", 1.0 / dt_median));
      if (options.rate_hz && std::fabs(*options.rate_hz - rate_from_time) > 0.01 * rate_from_time)
        throw InputError(source, std::nullopt, "rate_hz",
                         fmt::format("given rate {} Hz disagrees with the time column's {} Hz", *options.rate_hz, rate_from_time));
      rec.rate_hz = options.rate_hz.value_or(rate_from_time);
      rec.time_s = std::move(times);
    } else if (options.rate_hz) {
      rec.rate_hz = *options.rate_hz;
    } else {
      std::string names;
      for (std::size_t i = 0; i < header.size() && i < 8; ++i) names += (i ? ", " : "") + rig::excerpt(header[i]);
      if (header.size() > 8) names += fmt::format(", ... ({} columns)", header.size());
      throw InputError(source, fmt::format(
          "no sample rate: the file has no time column ({}no column named time/t/timestamp and none increasing at a regular "
          "step); add --rate HZ, the sample rate in Hz{}",
          names.empty() ? "" : "columns " + names + "; ", ncols > 1 ? ", and --column NAME to pick the signal" : ""));
    }
    return rec;
  }
}

Record read_record(const std::string& path, const ReadOptions& options) {
  const RecordFormat format = resolve_record_format(path, options.format);
  check_record_limits(path, format);
  const std::string bytes = read_file_bytes(path);
  if (bytes.empty()) throw InputError(path, "empty file");
  Record rec;
  if (format == RecordFormat::kCsv) {
    rec = parse_csv_record(bytes, path, options);
  } else {
    check_rate(options.rate_hz, path);
    if (options.column) throw InputError(path, std::nullopt, "column", "a raw f32/f64 record has one column");
    const std::size_t size = raw_sample_bytes(format);
    const char* name = to_string(format);
    if (bytes.size() % size != 0)
      throw InputError(path, fmt::format("size {} bytes is not a multiple of {} ({} samples)", bytes.size(), size, name));
    const std::size_t n = bytes.size() / size;
    rec.values.resize(n);
    for (std::size_t i = 0; i < n; ++i) {
      const char* p = bytes.data() + i * size;
      double v = 0.0;
      if (size == 4) {
        std::uint32_t u = 0;
        std::memcpy(&u, p, 4);
        if constexpr (std::endian::native == std::endian::big) u = __builtin_bswap32(u);
        v = static_cast<double>(std::bit_cast<float>(u));
      } else {
        std::uint64_t u = 0;
        std::memcpy(&u, p, 8);
        if constexpr (std::endian::native == std::endian::big) u = __builtin_bswap64(u);
        v = std::bit_cast<double>(u);
      }
      if (!std::isfinite(v))
        throw InputError(path, std::nullopt, fmt::format("sample {} (byte offset {})", i, i * size), "NaN or Inf not allowed");
      rec.values[i] = v;
    }
    if (n < options.min_samples)
      throw InputError(path, fmt::format("too few samples: {}, need at least {}", n, options.min_samples));
    if (!options.rate_hz) throw InputError(path, fmt::format("no sample rate: a raw {} record needs the rate (--rate)", name));
    rec.rate_hz = *options.rate_hz;
    rec.source = path;
    rec.column = "#0";
  }
  rec.sha256 = sha256_hex(bytes);
  return rec;
}

std::string sha256_file(const std::string& path) { return sha256_hex(read_file_bytes(path)); }

void write_raw_record(const std::string& path, const std::vector<double>& values, RecordFormat format) {
  if (format != RecordFormat::kF32 && format != RecordFormat::kF64)
    throw std::invalid_argument("write_raw_record: format must be f32 or f64");
  std::string bytes;
  const std::size_t size = format == RecordFormat::kF32 ? 4 : 8;
  bytes.resize(values.size() * size);
  for (std::size_t i = 0; i < values.size(); ++i) {
    char* p = bytes.data() + i * size;
    if (size == 4) {
      auto u = std::bit_cast<std::uint32_t>(static_cast<float>(values[i]));
      if constexpr (std::endian::native == std::endian::big) u = __builtin_bswap32(u);
      std::memcpy(p, &u, 4);
    } else {
      auto u = std::bit_cast<std::uint64_t>(values[i]);
      if constexpr (std::endian::native == std::endian::big) u = __builtin_bswap64(u);
      std::memcpy(p, &u, 8);
    }
  }
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) throw InputError(path, fmt::format("cannot write: {}", std::strerror(errno)));
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  if (!out) throw InputError(path, "write error");
}

}  // namespace rig::analysis
