// `rig allan FILE`: overlapping Allan deviation of a rate record, with the IEEE 952 read-off.
#include <algorithm>
#include <bit>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <span>

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>
#include <limits>
#include <cmath>
#include <optional>
#include <memory>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <fmt/core.h>
#include <nlohmann/json.hpp>

#include "rig/analysis/allan.hpp"
#include "rig/analysis/record_io.hpp"
#include "rig/cli/command.hpp"
#include "rig/cli/flag_checks.hpp"
#include "rig/support/checked_number.hpp"
#include "rig/support/errors.hpp"
#include "rig/support/input_limits.hpp"

// Named per command so the commands compile as one unity source (rig/cli/CMakeLists.txt).
namespace rig_cmd_allan {
namespace {

namespace ra = rig::analysis;

struct Opts {
  std::string file;
  std::optional<double> rate_hz;
  std::string format = "auto";
  std::optional<std::string> column;
  std::string taus = "octave";
  std::string units;
  double confidence = 0.683;
  bool json = false;
};

std::vector<std::size_t> parse_taus(const std::string& text, std::size_t n) {
  try {
    if (text == "octave") return ra::allan_factors(n, ra::TauSpacing::kOctave);
    if (text == "decade") return ra::allan_factors(n, ra::TauSpacing::kDecade);
    if (text == "all") return ra::allan_factors(n, ra::TauSpacing::kAll);
  } catch (const std::invalid_argument& e) {
    throw rig::InputError("--taus", std::nullopt, text, e.what());
  }
  std::vector<std::size_t> out;
  std::size_t pos = 0;
  while (pos <= text.size()) {
    const std::size_t comma = std::min(text.find(',', pos), text.size());
    const std::string item = text.substr(pos, comma - pos);
    if (item.empty() || item.find_first_not_of("0123456789") != std::string::npos || item.size() > 15)
      throw rig::InputError("--taus", std::nullopt, item,
                            "expected octave, decade, all or comma-separated averaging factors (e.g. 1,10,100)");
    const std::size_t m = std::stoull(item);
    if (m < 1 || m > n / 2)
      throw rig::InputError("--taus", std::nullopt, item,
                            fmt::format("averaging factor must be 1..{} (half the {} samples)", n / 2, n));
    out.push_back(m);
    pos = comma + 1;
  }
  std::sort(out.begin(), out.end());
  out.erase(std::unique(out.begin(), out.end()), out.end());
  return out;
}

// The rate unit, from --units or the column name's suffix; the angle unit is it without "/s".
std::string rate_units(const Opts& o, const std::string& column) {
  if (!o.units.empty()) return o.units;
  auto ends = [&](const char* s) {
    const std::string suf(s);
    return column.size() >= suf.size() && column.compare(column.size() - suf.size(), suf.size(), suf) == 0;
  };
  if (ends("_dps") || ends("_deg_s")) return "deg/s";
  if (ends("_rps") || ends("_rad_s")) return "rad/s";
  return "units/s";
}

// Overflow or underflow of double precision is an error, never an "inf" or "0" printed as a
// result: the samples' spread about their mean must lie in [kMinSpread, kMaxSpread] (a constant
// record, spread 0, has Allan deviation 0 and passes), and every point must come out finite and
// not subnormal. Squares of phase differences overflow near 1e154 and underflow near 1e-154, less
// the record's length; the limits leave room for 5e7 samples (docs/allan.md).
constexpr double kMaxSpread = 1e100, kMinSpread = 1e-100;
template <typename Sample>  // double from a CSV, float or double mapped from a raw record
void check_allan_range(const std::string& file, std::span<const Sample> y, const ra::AllanCurve& curve) {
  long double sum = 0.0L;
  for (double v : y) sum += v;
  const double mean = static_cast<double>(sum / static_cast<long double>(y.size()));
  double spread = 0.0;
  std::size_t at = 0;
  for (std::size_t i = 0; i < y.size(); ++i)
    if (std::abs(y[i] - mean) > spread) spread = std::abs(y[i] - mean), at = i;
  if (!std::isfinite(mean) || spread > kMaxSpread)
    throw rig::InputError(file, std::nullopt, fmt::format("sample {}", at),
                          fmt::format("value {} lies {} from the mean {}: the Allan deviation would overflow double "
                                      "precision (spread about the mean must be at most {:g}; rescale the record)",
                                      y[at], spread, mean, kMaxSpread));
  if (spread > 0.0 && spread < kMinSpread)
    throw rig::InputError(file, fmt::format("the samples differ from their mean by at most {}: the Allan deviation would "
                                            "underflow double precision (spread must be at least {:g}; rescale the record)",
                                            spread, kMinSpread));
  for (const auto& p : curve.points) {
    const bool bad = !std::isfinite(p.adev) || !std::isfinite(p.lo) || !std::isfinite(p.hi);
    const bool subnormal = p.adev != 0.0 && std::abs(p.adev) < std::numeric_limits<double>::min();
    if (bad || subnormal)
      throw rig::InputError(file, fmt::format("Allan deviation at tau = {} s is {} ({}): the computation {} double "
                                              "precision; rescale the record",
                                              p.tau_s, p.adev, bad ? "not finite" : "subnormal",
                                              bad ? "overflowed" : "underflowed"));
  }
}

nlohmann::json num(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); }


// A raw f32/f64 record mapped read-only: the samples are read in place, no copy of the file.
class MappedFile {
 public:
  explicit MappedFile(const std::string& path) {
    fd_ = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd_ < 0) throw rig::InputError(path, fmt::format("cannot open: {}", std::strerror(errno)));
    struct stat st {};
    if (::fstat(fd_, &st) != 0 || !S_ISREG(st.st_mode)) {
      ::close(fd_);
      throw rig::InputError(path, "not a regular file");
    }
    size_ = static_cast<std::size_t>(st.st_size);
    if (size_ > 0) {
      void* p = ::mmap(nullptr, size_, PROT_READ, MAP_PRIVATE | MAP_POPULATE, fd_, 0);
      if (p == MAP_FAILED) {
        ::close(fd_);
        throw rig::InputError(path, fmt::format("cannot map: {}", std::strerror(errno)));
      }
      ::madvise(p, size_, MADV_SEQUENTIAL);
      data_ = p;
    }
  }
  ~MappedFile() {
    if (data_) ::munmap(data_, size_);
    if (fd_ >= 0) ::close(fd_);
  }
  MappedFile(const MappedFile&) = delete;
  MappedFile& operator=(const MappedFile&) = delete;
  const void* data() const { return data_; }
  std::size_t size() const { return size_; }

 private:
  int fd_ = -1;
  void* data_ = nullptr;
  std::size_t size_ = 0;
};

nlohmann::json term_json(const ra::NoiseTerm& t, double scale = 1.0) {
  if (!t.found) return nullptr;
  return {{"value", t.value * scale}, {"lo", t.lo * scale}, {"hi", t.hi * scale}, {"edf", t.edf}, {"point", t.point},
          {"slope", t.slope}};
}

int run(const Opts& o) {
  if (o.column) rig::check_column_text(*o.column, {"--column", {}, ""});
  if (!(o.confidence > 0.0 && o.confidence < 1.0))
    throw rig::InputError("--confidence", std::nullopt, fmt::format("{}", o.confidence), "must be in (0, 1)");
  const ra::RecordFormat format = ra::resolve_record_format(o.file, ra::parse_record_format(o.format));
  ra::AllanCurve curve;
  std::string source = o.file, column;
  std::size_t n = 0;
  double rate_hz = 0.0;
  auto compute = [&](auto samples, double rate) {
    n = samples.size();
    rate_hz = rate;
    const auto factors = parse_taus(o.taus, n);
    try {
      curve = ra::allan_deviation(samples, rate, factors, o.confidence);
    } catch (const std::invalid_argument& e) {
      throw rig::InputError(o.file, e.what());
    }    check_allan_range(o.file, samples, curve);
  };
  if (format == ra::RecordFormat::kCsv) {
    ra::ReadOptions ro;
    ro.format = format;
    ro.column = o.column;
    ro.rate_hz = o.rate_hz;
    const ra::Record rec = ra::read_record(o.file, ro);
    source = rec.source;
    column = rec.column;
    compute(std::span<const double>(rec.values), rec.rate_hz);
  } else {
    const char* name = ra::to_string(format);
    const std::size_t size = ra::raw_sample_bytes(format);
    if (o.column) throw rig::InputError(o.file, std::nullopt, "column", "a raw f32/f64 record has one column");
    if (!o.rate_hz) throw rig::InputError(o.file, fmt::format("no sample rate: a raw {} record needs the rate; add --rate HZ", name));
    if (!(*o.rate_hz > 0.0) || !std::isfinite(*o.rate_hz))
      throw rig::InputError(o.file, std::nullopt, "rate_hz", fmt::format("sample rate must be positive and finite, got {}", *o.rate_hz));
    // Mapped, not copied: the cap is the file's size (rig/support/input_limits.hpp).
    rig::check_input_file(o.file, rig::kMaxRecordFileBytes, "record file");
    const MappedFile file(o.file);
    if (file.size() == 0) throw rig::InputError(o.file, "empty file");
    if (file.size() % size != 0)
      throw rig::InputError(o.file, fmt::format("size {} bytes is not a multiple of {} ({} samples)", file.size(), size, name));
    static_assert(std::endian::native == std::endian::little, "raw records are little-endian and read in place");
    column = "#0";
    if (format == ra::RecordFormat::kF32)
      compute(std::span<const float>(static_cast<const float*>(file.data()), file.size() / 4), *o.rate_hz);
    else
      compute(std::span<const double>(static_cast<const double*>(file.data()), file.size() / 8), *o.rate_hz);
  }

  const auto terms = ra::read_noise_terms(curve);
  const std::string u = rate_units(o, column);
  const bool per_s = u.size() > 2 && u.compare(u.size() - 2, 2, "/s") == 0;
  const std::string angle = per_s ? u.substr(0, u.size() - 2) : u + "*s";
  const std::string arw_u = angle + "/sqrt(s)", arw_h_u = angle + "/sqrt(h)", rrw_u = u + "/sqrt(s)";
  const double conf = 100.0 * curve.confidence;

  if (o.json) {
    nlohmann::json j;
    nlohmann::json tau = nlohmann::json::array(), m = tau, adev = tau, lo = tau, hi = tau, edf = tau, nt = tau, noise = tau,
                   slope = tau;
    for (const auto& p : curve.points) {
      tau.push_back(p.tau_s);
      m.push_back(p.m);
      adev.push_back(p.adev);
      lo.push_back(p.lo);
      hi.push_back(p.hi);
      edf.push_back(p.edf);
      nt.push_back(p.n_terms);
      noise.push_back(ra::to_string(p.noise));
      slope.push_back(p.slope);
    }
    j["source"] = source;
    j["column"] = column;
    j["n"] = n;
    j["rate_hz"] = rate_hz;
    j["confidence"] = curve.confidence;
    j["edf_model"] = "Howe-Allan-Barnes EDF for the noise type of each point's local slope (NIST SP 1065 Table 5), chi-square bounds";
    j["tau"] = tau;
    j["m"] = m;
    j["adev"] = adev;
    j["lo"] = lo;
    j["hi"] = hi;
    j["edf"] = edf;
    j["n_terms"] = nt;
    j["noise"] = noise;
    j["slope"] = slope;
    j["arw"] = num(terms.arw.value);
    j["arw_per_sqrt_hour"] = num(terms.arw.value * 60.0);
    j["bias_instability"] = num(terms.bias_instability.value);
    j["rrw"] = num(terms.rrw.value);
    j["terms"] = {{"arw", term_json(terms.arw)},
                  {"arw_per_sqrt_hour", term_json(terms.arw, 60.0)},
                  {"bias_instability", term_json(terms.bias_instability)},
                  {"bias_instability_minimum_adev", term_json(terms.bias_instability, ra::kBiasInstabilityFactor)},
                  {"bias_instability_global", term_json(terms.bias_instability_global)},
                  {"bias_instability_global_minimum_adev", term_json(terms.bias_instability_global, ra::kBiasInstabilityFactor)},
                  {"rrw", term_json(terms.rrw)}};
    j["units"] = {{"tau", "s"}, {"adev", u}, {"arw", arw_u}, {"arw_per_sqrt_hour", arw_h_u},
                  {"bias_instability", u}, {"rrw", rrw_u}};
    fmt::print("{}\n", j.dump(2, ' ', false, nlohmann::json::error_handler_t::replace));
    return rig::kExitOk;
  }
  fmt::print("{}: column {}, {} samples at {} Hz; overlapping Allan deviation, {:.1f} % bounds (EDF by noise type)\n",
             source, column, n, rate_hz, conf);
  fmt::print("{:>12}  {:>9}  {:>12}  {:>12}  {:>12}  {:>10}  {:>6}  {:>9}  {}\n", "tau_s", "m", fmt::format("adev [{}]", u),
             "lo", "hi", "n_terms", "slope", "edf", "noise (EDF model)");
  for (const auto& p : curve.points)
    fmt::print("{:>12.6g}  {:>9}  {:>12.5g}  {:>12.5g}  {:>12.5g}  {:>10}  {:>6.2f}  {:>9.4g}  {}\n", p.tau_s, p.m, p.adev, p.lo,
               p.hi, p.n_terms, p.slope, p.edf, ra::to_string(p.noise));
  fmt::print("\n");
  const auto& arw = terms.arw;
  if (arw.found)
    fmt::print("angle random walk   N = {:.4g} {} = {:.4g} {} ({:.4g} .. {:.4g}, {:.0f} edf)  (slope -1/2 line at tau = 1 s, through tau = {:g} s)\n",
               arw.value, arw_u, arw.value * 60.0, arw_h_u, arw.lo * 60.0, arw.hi * 60.0, arw.edf,
               curve.points[arw.point].tau_s);
  else
    fmt::print("angle random walk   not found (no slope -1/2 region)\n");
  auto bias_line = [&](const char* label, const ra::NoiseTerm& b) {
    fmt::print("{} B = {:.4g} {} ({:.4g} .. {:.4g}, {:.3g} edf){}  (ADEV {:.4g} at tau = {:g} s, / 0.664)\n", label, b.value, u,
               b.lo, b.hi, b.edf, per_s ? fmt::format(" = {:.4g} {}/h", b.value * 3600.0, angle) : std::string{}, b.minimum,
               curve.points[b.point].tau_s);
  };
  if (terms.bias_instability.found) bias_line("bias instability   ", terms.bias_instability);
  else fmt::print("bias instability    not found (no interior minimum: record too short or curve monotonic)\n");
  if (terms.bias_instability_global.found && terms.bias_instability_global.point != terms.bias_instability.point)
    bias_line("  global minimum   ", terms.bias_instability_global);
  if (terms.rrw.found)
    fmt::print("rate random walk    K = {:.4g} {} ({:.4g} .. {:.4g}, {:.3g} edf)  (slope +1/2 line at tau = 3 s, through tau = {:g} s)\n",
               terms.rrw.value, rrw_u, terms.rrw.lo, terms.rrw.hi, terms.rrw.edf, curve.points[terms.rrw.point].tau_s);
  else
    fmt::print("rate random walk    not found (no slope +1/2 region)\n");
  fmt::print("intervals: {:.1f} % chi-square bounds of the ADEV point each term is read at\n", conf);
  return rig::kExitOk;
}

const bool registered = rig::cli::register_command(
    {50, "allan", "Overlapping Allan deviation of a rate record, with ARW / bias instability / RRW",
     [](CLI::App& sub) -> rig::cli::Runner {
       auto o = std::make_shared<Opts>();
       sub.add_option("file", o->file, "record: CSV, .f32 or .f64")->required();
       sub.add_option("--rate", o->rate_hz, "sample rate in Hz (needed for raw formats / CSV without time)")
           ->check(rig::cli::positive_finite());
       sub.add_option("--format", o->format, "csv, f32, f64 or auto (by extension)")->capture_default_str();
       sub.add_option("--column", o->column, "CSV value column: 0-based index or header name");
       sub.add_option("--taus", o->taus, "octave, decade (1,2,4 per decade), all, or factors like 1,10,100")
           ->capture_default_str();
       sub.add_option("--units", o->units, "rate unit of the samples, e.g. deg/s (default: from the column name)");
       sub.add_option("--confidence", o->confidence, "two-sided confidence of the bounds")->capture_default_str();
       sub.add_flag("--json", o->json, "print JSON instead of a table");
       return [o] { return run(*o); };
     }});

}  // namespace
}  // namespace rig_cmd_allan
