// `rig allan FILE`: overlapping Allan deviation of a rate record, with the IEEE 952 read-off.
#include <algorithm>
#include <limits>
#include <span>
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
void check_allan_range(const std::string& file, std::span<const double> y, const ra::AllanCurve& curve) {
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
       return [o] {
         if (o->column) rig::check_column_text(*o->column, {"--column", {}, ""});
         ra::ReadOptions ro;
         ro.format = ra::parse_record_format(o->format);
         ro.column = o->column;
         ro.rate_hz = o->rate_hz;
         const ra::Record rec = ra::read_record(o->file, ro);
         const auto factors = parse_taus(o->taus, rec.values.size());
         if (!(o->confidence > 0.0 && o->confidence < 1.0))
           throw rig::InputError("--confidence", std::nullopt, fmt::format("{}", o->confidence), "must be in (0, 1)");
         ra::AllanCurve curve;
         try {
           curve = ra::allan_deviation(rec.values, rec.rate_hz, factors, o->confidence);
         } catch (const std::invalid_argument& e) {
           throw rig::InputError(o->file, e.what());
         }
         check_allan_range(o->file, rec.values, curve);
         const auto terms = ra::read_noise_terms(curve);
         const std::string u = rate_units(*o, rec.column);
         const bool per_s = u.size() > 2 && u.compare(u.size() - 2, 2, "/s") == 0;
         const std::string angle = per_s ? u.substr(0, u.size() - 2) : u + "*s";
         const std::string arw_u = angle + "/sqrt(s)", arw_h_u = angle + "/sqrt(h)", rrw_u = u + "/sqrt(s)";
         const double arw = terms.arw.value, bi = terms.bias_instability.value, rrw = terms.rrw.value;

         if (o->json) {
           nlohmann::json j;
           nlohmann::json tau = nlohmann::json::array(), m = tau, adev = tau, lo = tau, hi = tau, edf = tau, nt = tau;
           for (const auto& p : curve.points) {
             tau.push_back(p.tau_s);
             m.push_back(p.m);
             adev.push_back(p.adev);
             lo.push_back(p.lo);
             hi.push_back(p.hi);
             edf.push_back(p.edf);
             nt.push_back(p.n_terms);
           }
           j["source"] = rec.source;
           j["column"] = rec.column;
           j["n"] = rec.values.size();
           j["rate_hz"] = rec.rate_hz;
           j["confidence"] = curve.confidence;
           j["edf_model"] = "white FM (Howe-Allan-Barnes), chi-square bounds";
           j["tau"] = tau;
           j["m"] = m;
           j["adev"] = adev;
           j["lo"] = lo;
           j["hi"] = hi;
           j["edf"] = edf;
           j["n_terms"] = nt;
           j["arw"] = num(arw);
           j["arw_per_sqrt_hour"] = num(arw * 60.0);
           j["bias_instability"] = num(bi);
           j["rrw"] = num(rrw);
           j["units"] = {{"tau", "s"}, {"adev", u}, {"arw", arw_u}, {"arw_per_sqrt_hour", arw_h_u},
                         {"bias_instability", u}, {"rrw", rrw_u}};
           fmt::print("{}\n", j.dump(2, ' ', false, nlohmann::json::error_handler_t::replace));
           return rig::kExitOk;
         }
         fmt::print("{}: column {}, {} samples at {} Hz; overlapping Allan deviation, {:.1f} % bounds (white-FM EDF)\n",
                    rec.source, rec.column, rec.values.size(), rec.rate_hz, 100.0 * curve.confidence);
         fmt::print("{:>12}  {:>9}  {:>12}  {:>12}  {:>12}  {:>10}\n", "tau_s", "m", fmt::format("adev [{}]", u), "lo",
                    "hi", "n_terms");
         for (const auto& p : curve.points)
           fmt::print("{:>12.6g}  {:>9}  {:>12.5g}  {:>12.5g}  {:>12.5g}  {:>10}\n", p.tau_s, p.m, p.adev, p.lo, p.hi,
                      p.n_terms);
         fmt::print("\n");
         if (terms.arw.found)
           fmt::print("angle random walk   N = {:.4g} {} = {:.4g} {}  (slope -1/2 line at tau = 1 s, through tau = {:g} s)\n",
                      arw, arw_u, arw * 60.0, arw_h_u, curve.points[terms.arw.point].tau_s);
         else
           fmt::print("angle random walk   not found (no slope -1/2 region)\n");
         if (terms.bias_instability.found)
           fmt::print("bias instability    B = {:.4g} {}{}  (minimum {:.4g} at tau = {:g} s, / 0.664)\n", bi, u,
                      per_s ? fmt::format(" = {:.4g} {}/h", bi * 3600.0, angle) : std::string{},
                      curve.points[terms.bias_instability.point].adev, curve.points[terms.bias_instability.point].tau_s);
         else
           fmt::print("bias instability    not found (no interior minimum: record too short or curve monotonic)\n");
         if (terms.rrw.found)
           fmt::print("rate random walk    K = {:.4g} {}  (slope +1/2 line at tau = 3 s, through tau = {:g} s)\n", rrw,
                      rrw_u, curve.points[terms.rrw.point].tau_s);
         else
           fmt::print("rate random walk    not found (no slope +1/2 region)\n");
         return rig::kExitOk;
       };
     }});

}  // namespace
