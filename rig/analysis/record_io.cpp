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
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (in.bad()) throw InputError(path, "read error");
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

void split(std::string_view line, Delimiter d, std::vector<std::string_view>& fields) {
  fields.clear();
  if (d == Delimiter::kSpace) {
    std::size_t i = 0;
    while (i < line.size()) {
      while (i < line.size() && (line[i] == ' ' || line[i] == '\t' || line[i] == '\r')) ++i;
      if (i >= line.size()) break;
      const std::size_t start = i;
      while (i < line.size() && line[i] != ' ' && line[i] != '\t' && line[i] != '\r') ++i;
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

double median(std::vector<double> v) {
  const std::size_t mid = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(mid), v.end());
  const double hi = v[mid];
  if (v.size() % 2 == 1) return hi;
  const double lo = *std::max_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(mid));
  return lo + (hi - lo) / 2.0;
}

void check_rate(const std::optional<double>& rate_hz, const std::string& source) {
  if (rate_hz && !(std::isfinite(*rate_hz) && *rate_hz > 0.0))
    throw InputError(source, std::nullopt, "rate_hz", fmt::format("sample rate must be positive and finite, got {}", *rate_hz));
}

// The caps of rig/support/input_limits.hpp, before anything is read: a regular file within the
// size limit, and for raw formats within the sample limit (CSV rows are counted as they are read).
void check_record_limits(const std::string& path, RecordFormat format) {
  const std::uint64_t bytes = rig::check_input_file(path, rig::kMaxRecordFileBytes, "record file");
  const std::uint64_t width = format == RecordFormat::kF32 ? 4 : format == RecordFormat::kF64 ? 8 : 0;
  if (width && bytes / width > rig::kMaxRecordSamples)
    throw InputError(path, fmt::format("{} samples: more than the limit of {} samples in a record", bytes / width,
                                       rig::kMaxRecordSamples));
}

}  // namespace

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
  if (text.find_first_not_of(" \t\r\n") == std::string_view::npos) throw InputError(source, "empty file");

  std::vector<std::string_view> fields;
  Delimiter delim = Delimiter::kComma;
  bool have_layout = false;
  std::size_t ncols = 0;
  std::vector<std::string> header;
  std::optional<std::size_t> value_col, time_col;
  std::vector<double> times;
  std::vector<std::size_t> row_lines;  // line number of each row, for error messages
  std::size_t first_blank_line = 0;    // a blank line seen; an error if data follows

  auto choose_columns = [&](std::size_t header_line) {
    if (!header.empty()) {
      for (std::size_t i = 0; i < ncols; ++i)
        if (ncols > 1 && is_time_name(header[i])) {
          time_col = i;
          break;
        }
    } else if (ncols == 2) {
      time_col = 0;
    }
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
      if (time_col && *value_col == *time_col) {
        if (header.empty()) time_col.reset();  // two unnamed columns, the user picked column 0 as values
        else throw InputError(source, header_line, "column", fmt::format("column '{}' is the time column", c));
      }
    } else {
      value_col = (time_col && *time_col == 0) ? 1 : 0;
    }
    rec.column = header.empty() ? fmt::format("#{}", *value_col) : header[*value_col];
  };

  auto field_name = [&](std::size_t col) {
    return header.empty() ? fmt::format("column {}", col) : fmt::format("column {} {}", col, rig::excerpt(header[col]));
  };

  std::size_t line_no = 0;
  std::size_t pos = 0;
  while (pos < text.size()) {
    std::size_t eol = text.find('\n', pos);
    if (eol == std::string_view::npos) eol = text.size();
    const std::string_view raw = text.substr(pos, eol - pos);
    pos = eol + 1;
    ++line_no;
    const std::string_view line = trim(raw);
    if (line.empty()) {
      if (first_blank_line == 0) first_blank_line = line_no;
      continue;
    }
    if (line.front() == '#') continue;
    if (first_blank_line != 0)
      throw InputError(source, first_blank_line, "", "blank line inside the data (blank lines are allowed only at the end)");

    if (!have_layout) {
      delim = detect_delimiter(line);
      split(line, delim, fields);
      ncols = fields.size();
      bool numeric = true;
      double dummy = 0.0;
      for (auto f : fields) numeric = numeric && parse_number(f, dummy);
      have_layout = true;
      if (!numeric) {
        for (auto f : fields) header.emplace_back(unquote(f));
        choose_columns(line_no);
        continue;
      }
      choose_columns(line_no);
    } else {
      split(line, delim, fields);
    }
    if (fields.size() != ncols)
      throw InputError(source, line_no, "", fmt::format("expected {} fields separated by {}, found {}", ncols, delimiter_name(delim), fields.size()));

    double v = 0.0;
    if (!parse_number(fields[*value_col], v))
      throw InputError(source, line_no, field_name(*value_col), fmt::format("not a number: {}", rig::excerpt(fields[*value_col])));
    if (!std::isfinite(v))
      throw InputError(source, line_no, field_name(*value_col), fmt::format("NaN or Inf not allowed: {}", rig::excerpt(fields[*value_col])));
    if (rec.values.size() == rig::kMaxRecordSamples)
      throw InputError(source, line_no, "", fmt::format("more than the limit of {} samples in a record", rig::kMaxRecordSamples));
    rec.values.push_back(v);
    if (time_col) {
      double t = 0.0;
      if (!parse_number(fields[*time_col], t))
        throw InputError(source, line_no, field_name(*time_col), fmt::format("not a number: {}", rig::excerpt(fields[*time_col])));
      if (!std::isfinite(t))
        throw InputError(source, line_no, field_name(*time_col), fmt::format("NaN or Inf not allowed: {}", rig::excerpt(fields[*time_col])));
      if (!times.empty() && !(t > times.back()))
        throw InputError(source, line_no, field_name(*time_col),
                         fmt::format("time must increase strictly: {} after {}", fields[*time_col], times.back()));
      times.push_back(t);
    }
    row_lines.push_back(line_no);
  }

  if (rec.values.empty()) throw InputError(source, "no data rows");
  if (rec.values.size() < options.min_samples)
    throw InputError(source, fmt::format("too few samples: {}, need at least {}", rec.values.size(), options.min_samples));

  if (time_col) {
    if (times.size() < 2) throw InputError(source, "a time column needs at least 2 rows to give a sample rate");
    std::vector<double> dt(times.size() - 1);
    for (std::size_t i = 0; i + 1 < times.size(); ++i) dt[i] = times[i + 1] - times[i];
    const double dt_median = median(dt);
    for (std::size_t i = 0; i < dt.size(); ++i)
      if (std::fabs(dt[i] - dt_median) > options.max_dt_deviation * dt_median)
        throw InputError(source, row_lines[i + 1], field_name(*time_col),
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
    throw InputError(source, "no sample rate: the file has no time column, give the rate (--rate)");
  }
  return rec;
}

Record read_record(const std::string& path, const ReadOptions& options) {
  RecordFormat format = options.format;
  if (format == RecordFormat::kAuto) {
    const std::string ext = lower(std::filesystem::path(path).extension().string());
    format = ext == ".f32" ? RecordFormat::kF32 : ext == ".f64" ? RecordFormat::kF64 : RecordFormat::kCsv;
  }
  check_record_limits(path, format);
  const std::string bytes = read_file_bytes(path);
  if (bytes.empty()) throw InputError(path, "empty file");
  Record rec;
  if (format == RecordFormat::kCsv) {
    rec = parse_csv_record(bytes, path, options);
  } else {
    check_rate(options.rate_hz, path);
    if (options.column) throw InputError(path, std::nullopt, "column", "a raw f32/f64 record has one column");
    const std::size_t size = format == RecordFormat::kF32 ? 4 : 8;
    const char* name = format == RecordFormat::kF32 ? "f32" : "f64";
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
