// Phase "score": every metric of the registry this run can measure, then the verdict of each
// criterion. Which part of the record each metric uses is stated in the registry (Segment):
// conformance on every sample (the board against its models, nothing estimated), the paper's
// noise figures on the quiet scored samples, the rate signals on the scored segment, health and
// link from the stream. Adding a metric: its registry entry, and one `sheet.add` here.
#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>
#include <span>

#include <fmt/format.h>

#include "c3x_float.h"
#include "kf_response.hpp"
#include "rig/analysis/dynamics.hpp"
#include "rig/analysis/allan.hpp"
#include "rig/core/judge.hpp"
#include "rig/core/metric_registry.hpp"
#include "rig/core/phases.hpp"
#include "rig/core/scoring.hpp"

namespace rig::core {
namespace {

namespace an = rig::analysis;
namespace fl = dsp::filter;
constexpr double kGainTolerance = 1e-3;  // convergence: every gain component within this of steady state

// The samples of x in `windows`: a view when they are one stretch (a run without rate signals:
// no copy of a long record), else a copy of the stretches end to end.
struct Gathered {
  std::vector<double> copy;
  std::span<const double> view;
};
Gathered gather(std::span<const double> x, const std::vector<Window>& windows) {
  Gathered g;
  if (windows.size() == 1) {
    g.view = x.subspan(windows[0].begin, windows[0].size());
    return g;
  }
  for (const auto& w : windows) g.copy.insert(g.copy.end(), x.begin() + static_cast<std::ptrdiff_t>(w.begin),
                                              x.begin() + static_cast<std::ptrdiff_t>(w.end));
  g.view = g.copy;
  return g;
}

nlohmann::json interval_json(const Interval& i) {
  return {{"ci", {i.lo, i.hi}}, {"confidence", i.confidence}, {"method", fmt::format("batch means, {} batches", i.batches)}};
}

nlohmann::json fault_bit_names(std::uint32_t flags) {
  static const std::pair<std::uint32_t, const char*> kBits[] = {
      {KF_FAULT_OVERFLOW, "overflow"},     {KF_FAULT_UNDERFLOW, "underflow"},
      {KF_FAULT_NONFINITE, "non-finite"},  {KF_FAULT_INNOVATION, "S <= 0"},
      {KF_FAULT_NOT_CONFIGURED, "not configured"}};
  nlohmann::json names = nlohmann::json::array();
  for (const auto& [bit, name] : kBits)
    if (flags & bit) names.push_back(name);
  if (flags & ~0x1Fu) names.push_back(fmt::format("unknown 0x{:X}", flags & ~0x1Fu));
  return names;
}

void add_allan(MetricSheet& sheet, const char* prefix, std::span<const double> y, double rate_hz) {
  const std::string arw = fmt::format("{}_arw", prefix), bi = fmt::format("{}_bias_instability", prefix);
  try {
    auto factors = an::allan_factors(y.size(), an::TauSpacing::kOctave);
    an::AllanCurve curve = an::allan_deviation(y, rate_hz, factors);
    an::NoiseTerms terms = an::read_noise_terms(curve);
    nlohmann::json tau = nlohmann::json::array(), adev = nlohmann::json::array();
    for (const auto& p : curve.points) {
      tau.push_back(p.tau_s);
      adev.push_back(p.adev);
    }
    nlohmann::json detail = {{"tau", tau}, {"adev", adev}, {"samples", y.size()}};
    // Where each slope line was read, in the curve's units (the report draws the lines from these).
    nlohmann::json read_off = nlohmann::json::object();
    const auto& pts = curve.points;
    if (terms.arw.found)
      read_off["arw"] = {{"point", terms.arw.point}, {"slope", -0.5}, {"tau_s", 1.0}, {"adev", terms.arw.value}};
    if (terms.bias_instability.found)
      read_off["bias_instability"] = {{"point", terms.bias_instability.point}, {"slope", 0.0},
                                      {"tau_s", pts[terms.bias_instability.point].tau_s},
                                      {"adev", pts[terms.bias_instability.point].adev}};
    if (terms.rrw.found)
      read_off["rrw"] = {{"point", terms.rrw.point}, {"slope", 0.5}, {"tau_s", 3.0}, {"adev", terms.rrw.value}};
    detail["read_off"] = std::move(read_off);
    if (!terms.arw.found) detail["why"] = "no slope -1/2 region in the Allan deviation";
    // The interval as factors of the value: the value is scaled to its display unit, the detail is not.
    if (terms.arw.found) detail["ci_relative"] = {terms.arw.lo / terms.arw.value, terms.arw.hi / terms.arw.value};
    if (terms.arw.found) detail["edf"] = terms.arw.edf;
    sheet.add(arw, terms.arw.found ? terms.arw.value : std::nan(""), detail);
    auto term_json = [&](const an::NoiseTerm& t) {
      return nlohmann::json{{"value", t.value}, {"ci", {t.lo, t.hi}}, {"edf", t.edf},
                            {"tau_s", curve.points[t.point].tau_s}, {"adev_minimum", t.minimum}};
    };
    nlohmann::json bi_detail = nlohmann::json::object();
    if (terms.bias_instability_global.found) bi_detail["global_minimum"] = term_json(terms.bias_instability_global);
    if (terms.bias_instability.found) {
      bi_detail["first_flat_minimum"] = term_json(terms.bias_instability);
      sheet.add(bi, terms.bias_instability.value, bi_detail);
    } else {
      sheet.not_measured(bi, "no flat minimum in the Allan deviation (the curve does not level off)");
    }
  } catch (const std::invalid_argument& e) {
    sheet.not_measured(arw, e.what());
    sheet.not_measured(bi, e.what());
  }
}

// filtered / raw of one Allan term (arw_ratio, bias_instability_ratio), both read by add_allan on
// the same stretch and stored in the same unit, so the ratio of the stored values is the ratio.
void add_allan_ratio(MetricSheet& sheet, const char* name, const char* raw_name, const char* filtered_name) {
  const rig::db::Metric* raw = sheet.find(raw_name);
  const rig::db::Metric* filtered = sheet.find(filtered_name);
  const double r = raw ? raw->value : NAN, f = filtered ? filtered->value : NAN;
  if (std::isnan(r) || std::isnan(f)) {
    const char* which = std::isnan(r) ? raw_name : filtered_name;
    const std::string why = sheet.why_not_measured(which);
    sheet.not_measured(name, fmt::format("{} not measured{}{}", which, why.empty() ? "" : ": ", why));
  } else if (!(r > 0)) {
    sheet.not_measured(name, fmt::format("{} is {}: no ratio", raw_name, r));
  } else {
    sheet.add(name, f / r, {{"raw", r}, {"filtered", f}, {"unit", raw->unit}});
  }
}

struct Series {
  std::vector<double> raw, filtered;  // decoded C3x words, every sample
};

// The board against the host's double reference and its bit-exact model; the gain trajectory of
// that model gives the convergence after the reset.
void score_conformance(const ScoreInput& in, const Series& s, MetricSheet& sheet, Scores& out) {
  const auto& words = in.plan.input_words;
  const auto& board = in.capture.output_words;
  dsp::filter::ReferenceFilter reference(in.plan.design.config);
  out.reference = reference.run(words);
  const auto& ref = out.reference;
  Deviation dev = deviation(s.filtered, ref);
  sheet.add("max_reference_deviation", dev.max_abs,
            {{"worst_index", dev.worst_index}, {"board", s.filtered[dev.worst_index]}, {"reference", ref[dev.worst_index]}});
  // The signed mean of board - reference, also in units of the single-precision ULP of the
  // reference value (2^(floor(log2|ref|) - 23)): a C3x board's STF truncates toward -inf, which
  // puts it about -0.5 ULP below a round-to-nearest reference on average (docs/c3x-float.md).
  long double diff_sum = 0, ulp_sum = 0;
  std::size_t ulp_count = 0;
  for (std::size_t k = 0; k < ref.size(); ++k) {
    const double d = s.filtered[k] - ref[k];
    diff_sum += d;
    if (ref[k] != 0.0 && std::isfinite(ref[k])) {
      ulp_sum += d / std::ldexp(1.0, std::ilogb(ref[k]) - 23);
      ++ulp_count;
    }
  }
  sheet.add("rms_reference_deviation", dev.rms,
            {{"mean", ref.empty() ? NAN : static_cast<double>(diff_sum / static_cast<long double>(ref.size()))},
             {"mean_ulp", ulp_count ? static_cast<double>(ulp_sum / static_cast<long double>(ulp_count)) : NAN},
             {"ulp", "single precision: 2^(floor(log2|reference|) - 23)"}});

  // The model is the arithmetic the scenario accepts ([board] arithmetic), never the one the board
  // claims: an IEEE board is not compared with an IEEE model by a C3x acceptance. Without one, the
  // board's word.
  const drivers::FloatFormat format = in.scenario.board.arithmetic.value_or(in.board.float_format);
  if (format != drivers::FloatFormat::c3x && format != drivers::FloatFormat::ieee32) {
    const std::string why = "no bit-exact model of a double board";
    for (const char* m : {"modelled_mismatch", "convergence_samples", "fault_flags_disagreement", "cycles_below_floor"})
      sheet.not_measured(m, why);
    return;
  }
  dsp::filter::ModelledFilter modelled(in.plan.design.config, format == drivers::FloatFormat::c3x ? dsp::filter::Arithmetic::c3x
                                                                                        : dsp::filter::Arithmetic::ieee32);
  const auto& gain = in.plan.design.gain;
  const unsigned n_state = in.plan.design.n;
  std::size_t mismatches = 0, first_mismatch = 0;
  std::size_t last_outside = std::numeric_limits<std::size_t>::max();  // last sample whose gain is out of tolerance
  bool fixed = false;
  double deviation_now = 0.0;
  // The model's C3x cycles of each batch as the link cut the stream (the cycle floor below).
  const std::size_t batch = in.capture.stats.batch_samples;
  const bool count_cycles = format == drivers::FloatFormat::c3x && batch > 0;
  std::vector<std::uint64_t> batch_model_cycles(count_cycles ? (words.size() + batch - 1) / batch : 0);
  for (std::size_t k = 0; k < words.size(); ++k) {
    if (modelled.step(words[k]) != board[k] && mismatches++ == 0) first_mismatch = k;
    if (count_cycles) batch_model_cycles[k / batch] += modelled.last_cycles();
    if (fixed) continue;  // the covariance recursion reached its fixed point: the gain no longer changes
    const kf_snapshot snap = modelled.snapshot();
    deviation_now = 0.0;
    for (unsigned i = 0; i < n_state; ++i) deviation_now = std::max(deviation_now, std::abs(snap.k[i] - gain[i]));
    if (deviation_now > kGainTolerance) last_outside = k;
    fixed = snap.p_fixed != 0;
  }
  sheet.add("modelled_mismatch", static_cast<double>(mismatches),
            mismatches ? nlohmann::json{{"first_index", first_mismatch}} : nlohmann::json(nullptr));
  sheet.add("modelled_fault_flags", static_cast<double>(modelled.faults()), {{"bits", fault_bit_names(modelled.faults())}});
  // The board's fault bits against the model's, both ways: a fault the model latched and the
  // board hides, or one the board reports that the model never latched.
  // Two reports are compared, each with the model: the STATUS after the stream must hold exactly
  // the model's bits, and the ERROR NUMERIC the board must send when a fault first latches
  // (docs/protocol.md 6.4) must have come, with bits the model latched, exactly when the model
  // latched any (it reports the first latch only, so it may hold fewer). A board that keeps
  // quiet during the stream and owns up only when asked fails too.
  {
    const std::uint32_t model = modelled.faults();
    const std::uint32_t during = in.capture.stats.board_numeric_flags, at_end = in.capture.end_fault_flags.value_or(0);
    const std::uint32_t reported = during | at_end;
    const bool error_missing = model != 0 && during == 0;
    const std::uint32_t disagree = (at_end ^ model) | (during & ~model) | (error_missing ? model : 0u);
    nlohmann::json detail = {{"board", reported}, {"model", model}, {"during_stream", during}, {"at_end", at_end},
                             {"board_bits", fault_bit_names(reported)}, {"model_bits", fault_bit_names(model)},
                             {"hidden", fault_bit_names(model & ~at_end)}, {"unexplained", fault_bit_names(reported & ~model)}};
    if (error_missing) detail["error_numeric_missing"] = "the model latched a fault and no ERROR NUMERIC came during the stream";
    sheet.add("fault_flags_disagreement", static_cast<double>(disagree), std::move(detail));
  }
  // FILTERED cycles below what the arithmetic needs: the model counts every instruction of a
  // straight-line routine with no parallel MPYF || ADDF; a board cannot run the same arithmetic in
  // fewer than half of them (two operations per cycle at best), so a batch reported below half
  // its modelled count (0 included) is implausible.
  if (count_cycles) {
    const auto& claimed = in.capture.stats.batch_cycles;
    std::size_t below = 0, first = 0;
    std::uint64_t first_claimed = 0, first_floor = 0;
    for (std::size_t b = 0; b < batch_model_cycles.size(); ++b) {
      const std::uint64_t floor = (batch_model_cycles[b] + 1) / 2;
      const std::uint64_t c = b < claimed.size() ? claimed[b] : 0;
      if (c < floor && below++ == 0) {
        first = b;
        first_claimed = c;
        first_floor = floor;
      }
    }
    nlohmann::json detail = {{"batches", batch_model_cycles.size()}, {"rule", "FILTERED cycles >= ceil(model cycles / 2)"}};
    if (below) detail["first"] = {{"batch", first}, {"first_index", first * batch}, {"cycles", first_claimed}, {"floor", first_floor}};
    sheet.add("cycles_below_floor", static_cast<double>(below), std::move(detail));
  } else {
    sheet.not_measured("cycles_below_floor", "the cycle model is the C3x arithmetic's; the accepted arithmetic is another");
  }
  const double samples = last_outside == std::numeric_limits<std::size_t>::max() ? 0.0 : static_cast<double>(last_outside + 1);
  if (mismatches > 0)
    sheet.not_measured("convergence_samples",
                       fmt::format("not claimed: the board's output differs from its bit-exact model at {} samples "
                                   "(first at index {}), so the model's gain is not the board's",
                                   mismatches, first_mismatch));
  else if (deviation_now > kGainTolerance)
    sheet.not_measured("convergence_samples",
                       fmt::format("the gain does not reach the design's steady state within the record (still {:.3g} "
                                   "away at the end, tolerance {:g})", deviation_now, kGainTolerance));
  else
    sheet.add("convergence_samples", samples,
              {{"tolerance", kGainTolerance}, {"source", "bit-exact model, matched by the board on every sample"},
               {"steady_state_gain", std::vector<double>(gain.data(), gain.data() + n_state)}});
}

// The paper's figures on the quiet scored samples, and the truth where it is known.
void score_noise(const ScoreInput& in, const Series& s, MetricSheet& sheet, Scores& out) {
  const auto quiet = in.calibration.segments.quiet(in.plan.settle_samples);
  const Gathered raw_quiet = gather(s.raw, quiet), filtered_quiet = gather(s.filtered, quiet);
  const std::span<const double> raw = raw_quiet.view, filtered = filtered_quiet.view;
  const double rate = in.source.rate_hz;
  if (raw.size() < kMinScoredSamples) {
    const std::string why = fmt::format("{} quiet scored samples, fewer than {} (rate signals and their settling "
                                        "margin of {} samples cover the rest)", raw.size(), kMinScoredSamples,
                                        in.plan.settle_samples);
    for (const char* m : {"variance_reduction", "mean_shift", "mean_shift_abs", "mean_shift_sigma", "raw_mean",
                          "filtered_mean", "raw_variance", "filtered_variance", "raw_covariance", "filtered_covariance",
                          "raw_arw", "filtered_arw", "raw_bias_instability", "filtered_bias_instability"})
      sheet.not_measured(m, why);
    for (const char* m : {"arw_ratio", "bias_instability_ratio"}) sheet.not_measured(m, why);
    if (in.source.truth)
      for (const char* m : {"truth_mean_error", "raw_truth_rms_error", "filtered_truth_rms_error"}) sheet.not_measured(m, why);
    out.table2 = {NAN, NAN, NAN, NAN, NAN, NAN};
    return;
  }
  Interval vr = variance_reduction(raw, filtered);
  sheet.add("variance_reduction", vr.value, interval_json(vr));
  Interval ms = mean_shift(raw, filtered);
  const double raw_sd = std::sqrt(variance_of(raw));
  sheet.add("mean_shift", ms.value, {{"signed_ci", {ms.lo, ms.hi}}, {"confidence", ms.confidence}});
  sheet.add("mean_shift_abs", std::abs(ms.value), {{"signed_ci", {ms.lo, ms.hi}}});
  sheet.add("mean_shift_sigma", std::abs(ms.value) / raw_sd,
            {{"signed_ci", {ms.lo / raw_sd, ms.hi / raw_sd}}, {"raw_sigma", raw_sd}});
  out.table2 = {mean_of(raw), mean_of(filtered), lag1_autocovariance(raw), lag1_autocovariance(filtered),
                variance_of(raw), variance_of(filtered)};
  sheet.add("raw_mean", out.table2.raw_mean);
  sheet.add("filtered_mean", out.table2.filtered_mean);
  sheet.add("raw_variance", out.table2.raw_variance);
  sheet.add("filtered_variance", out.table2.filtered_variance);
  sheet.add("raw_covariance", out.table2.raw_covariance);
  sheet.add("filtered_covariance", out.table2.filtered_covariance);
  // Allan deviation needs contiguous samples: the longest quiet stretch.
  const Window longest = *std::max_element(quiet.begin(), quiet.end(),
                                           [](const Window& a, const Window& b) { return a.size() < b.size(); });
  const auto stretch = [&](const std::vector<double>& x) {
    return std::span<const double>(x).subspan(longest.begin, longest.size());
  };
  add_allan(sheet, "raw", stretch(s.raw), rate);
  add_allan(sheet, "filtered", stretch(s.filtered), rate);
  add_allan_ratio(sheet, "arw_ratio", "raw_arw", "filtered_arw");
  add_allan_ratio(sheet, "bias_instability_ratio", "raw_bias_instability", "filtered_bias_instability");

  if (!in.source.truth) {
    for (const char* m : {"truth_mean_error", "raw_truth_rms_error", "filtered_truth_rms_error"})
      sheet.explain_absent(m, "a replayed record: the truth is unknown");
    return;
  }
  const Truth& truth = *in.source.truth;
  long double err_sum = 0, raw_sq = 0, filt_sq = 0;
  std::size_t count = 0;
  for (const auto& w : quiet)
    for (std::size_t k = w.begin; k < w.end; ++k) {
      const double t = truth.at(k, rate, in.source.signal.empty() ? 0.0 : in.source.signal[k]);
      err_sum += s.filtered[k] - t;
      raw_sq += (s.raw[k] - t) * (s.raw[k] - t);
      filt_sq += (s.filtered[k] - t) * (s.filtered[k] - t);
      ++count;
    }
  const auto nq = static_cast<long double>(count);
  sheet.add("truth_mean_error", std::abs(static_cast<double>(err_sum / nq)),
            {{"signed", static_cast<double>(err_sum / nq)}, {"true_bias", truth.bias}});
  sheet.add("raw_truth_rms_error", std::sqrt(static_cast<double>(raw_sq / nq)));
  sheet.add("filtered_truth_rms_error", std::sqrt(static_cast<double>(filt_sq / nq)));
}

void score_model(const ScoreInput& in, MetricSheet& sheet) {
  const Calibration& cal = in.calibration;
  const double bias = cal.trend.coefficients.empty() ? 0.0 : cal.trend.coefficients[0];
  sheet.add("calibration_bias", bias, {{"calibration_samples", cal.segments.calibration_end}});
  if (in.source.truth)
    sheet.add("calibration_bias_error", std::abs(bias - in.source.truth->bias),
              {{"signed", bias - in.source.truth->bias}, {"true_bias", in.source.truth->bias}});
  else
    sheet.explain_absent("calibration_bias_error", "a replayed record: the true bias is unknown");
  sheet.add("trend_degree", cal.trend.degree, {{"coefficients", cal.trend.coefficients}, {"method", cal.trend.method}});
  sheet.add("filter_q", in.plan.model.sigma2, {{"model", cal.model_source}});
  sheet.add("filter_r", in.plan.model.r, {{"rule", in.scenario.filter.r_rule}});
  add_fit_metrics(cal, sheet);  // model_loglik, fit_fallback (phase_calibrate.cpp)
}

// The tracking figure for the report: signal, response and their difference from the first
// non-zero sample of the [dynamics] test signal as min/max per bucket of at most
// kTraceBuckets buckets, so every excursion stays visible at a fixed size.
constexpr std::size_t kTraceBuckets = 600;
nlohmann::json tracking_trace(std::span<const double> signal, std::span<const double> response, std::size_t offset) {
  std::size_t first = 0;
  while (first < signal.size() && signal[first] == 0.0) ++first;
  const std::size_t n = signal.size() - first, buckets = std::min(n, kTraceBuckets);
  nlohmann::json smin = nlohmann::json::array(), smax = smin, rmin = smin, rmax = smin, emin = smin, emax = smin,
                 at = smin;
  for (std::size_t b = 0; b < buckets; ++b) {
    const std::size_t lo = first + b * n / buckets, hi = first + (b + 1) * n / buckets;
    double s0 = INFINITY, s1 = -INFINITY, r0 = INFINITY, r1 = -INFINITY, e0 = INFINITY, e1 = -INFINITY;
    for (std::size_t k = lo; k < hi; ++k) {
      s0 = std::min(s0, signal[k]), s1 = std::max(s1, signal[k]);
      r0 = std::min(r0, response[k]), r1 = std::max(r1, response[k]);
      e0 = std::min(e0, response[k] - signal[k]), e1 = std::max(e1, response[k] - signal[k]);
    }
    at.push_back(offset + lo), smin.push_back(s0), smax.push_back(s1), rmin.push_back(r0), rmax.push_back(r1);
    emin.push_back(e0), emax.push_back(e1);
  }
  return {{"first_sample", offset + first}, {"samples", n}, {"bucket_first_sample", at}, {"signal_min", smin},
          {"signal_max", smax}, {"response_min", rmin}, {"response_max", rmax}, {"error_min", emin}, {"error_max", emax}};
}

// ---- dynamics: the [dynamics] test signal on the board's output, beside the closed form ----

constexpr const char* kMeasuredDynamics[] = {
    "dc_gain",          "dc_gain_error",         "rise_time_s",    "rise_time_error_s",   "settling_time_s",
    "settling_time_error_s", "overshoot",        "overshoot_error", "group_delay_s",      "group_delay_error_s",
    "sine_gain_error",  "sine_phase_error_deg",  "bandwidth_3db_hz"};

double deg(double rad) { return rad * 180.0 / M_PI; }
// A phase difference in degrees, wrapped into (-180, 180].
double wrap_deg(double d) {
  d = std::fmod(d + 180.0, 360.0);
  if (d <= 0) d += 360.0;
  return d - 180.0;
}

// The configured filter's closed form (the design the board was sent): every run states it.
struct ClosedForm {
  std::optional<fl::ClosedLoop> loop;
  double dc = NAN, delay = NAN;
  fl::StepFigures step{NAN, NAN, NAN, NAN, 0};
  fl::Bandwidth bandwidth{NAN, false};
  std::string why;  // when loop or step is missing
};

ClosedForm closed_form(const ScoreInput& in) {
  ClosedForm c;
  try {
    c.loop = fl::closed_loop(in.plan.design, 1.0 / in.source.rate_hz);
    c.dc = fl::dc_gain(*c.loop);
    c.delay = fl::group_delay_low_s(*c.loop);
    c.bandwidth = fl::bandwidth_3db(*c.loop);
    c.step = fl::step_figures(*c.loop);
  } catch (const std::exception& e) {  // invalid_argument (period, dimension), domain_error (unstable loop)
    c.why = fmt::format("no closed form of the configured filter: {}", e.what());
  }
  return c;
}

void add_or_why(MetricSheet& sheet, const char* name, double value, const std::string& why, nlohmann::json detail = nullptr) {
  if (std::isnan(value)) sheet.not_measured(name, why);
  else sheet.add(name, value, std::move(detail));
}

void score_closed_form(const ScoreInput& in, const ClosedForm& c, MetricSheet& sheet) {
  const std::string why = c.why.empty() ? "the closed form's DC gain is 0: no step to normalise" : c.why;
  nlohmann::json design = nullptr;
  if (c.loop) {
    std::vector<double> k(c.loop->k.data(), c.loop->k.data() + c.loop->n);
    design = {{"steady_state_gain", k}, {"sample_period_s", c.loop->sample_period_s}, {"states", c.loop->n},
              {"source", "dsp::filter::closed_loop of the design sent to the board (kf_response.hpp)"}};
  }
  // What the DC gain means for a gyro, in words a report can quote (issue #9: the published filter
  // at R/Q = 100 under-reads a constant rate by about 18 %).
  if (!design.is_null() && std::isfinite(c.dc))
    design["finding"] = std::abs(c.dc - 1.0) > 1e-3
                            ? fmt::format("this filter passes a constant rate at {:.4f} of its value: it {}-reads it by "
                                          "{:.1f} %", c.dc, c.dc < 1.0 ? "under" : "over", 100.0 * std::abs(1.0 - c.dc))
                            : fmt::format("this filter passes a constant rate at {:.4f} of its value (within 0.1 %)", c.dc);
  add_or_why(sheet, "dc_gain_expected", c.dc, c.why, design);
  add_or_why(sheet, "rise_time_expected_s", c.step.rise_time_s, why, {{"samples", c.step.rise_time_s * in.source.rate_hz}});
  add_or_why(sheet, "settling_time_expected_s", c.step.settling_time_s, why,
             {{"samples", c.step.settling_time_s * in.source.rate_hz}});
  add_or_why(sheet, "overshoot_expected", c.step.overshoot, why);
  add_or_why(sheet, "group_delay_expected_s", c.delay, why, {{"samples", c.delay * in.source.rate_hz}});
  if (!c.loop) {
    sheet.not_measured("bandwidth_3db_expected_hz", c.why);
    return;
  }
  // Gain and phase on a log grid over the three decades below Nyquist, for plots.
  const double nyquist = 0.5 * in.source.rate_hz;
  nlohmann::json f = nlohmann::json::array(), g = nlohmann::json::array(), ph = nlohmann::json::array();
  for (int i = 0; i <= 60; ++i) {
    const double hz = nyquist * std::pow(10.0, -3.0 + 3.0 * i / 60.0);
    f.push_back(hz);
    g.push_back(fl::gain(*c.loop, hz));
    ph.push_back(deg(fl::phase_rad(*c.loop, hz)));
  }
  nlohmann::json detail = {{"curve", {{"f_hz", f}, {"gain", g}, {"phase_deg", ph}}}};
  if (c.bandwidth.reached) {
    sheet.add("bandwidth_3db_expected_hz", c.bandwidth.hz, std::move(detail));
  } else {
    detail["why"] = std::isnan(c.bandwidth.hz)
                        ? std::string("the closed form's DC gain is 0")
                        : fmt::format("the closed form's gain never falls 3 dB below its DC gain up to Nyquist ({:g} Hz, a "
                                      "lower bound)", nyquist);
    detail["lower_bound_hz"] = std::isnan(c.bandwidth.hz) ? nlohmann::json(nullptr) : nlohmann::json(c.bandwidth.hz);
    sheet.add("bandwidth_3db_expected_hz", NAN, std::move(detail));
  }
}

// |measured - expected| with the signed difference (and in sample periods for a time).
void add_error(MetricSheet& sheet, const char* name, double measured, double expected, const char* measured_name,
               double rate_hz, bool seconds) {
  if (std::isnan(measured) || std::isnan(expected)) {
    sheet.not_measured(name, fmt::format("{} not measured", std::isnan(measured) ? measured_name : "the closed form"));
    return;
  }
  nlohmann::json detail = {{"signed", measured - expected}, {"measured", measured}, {"expected", expected}};
  if (seconds) detail["samples"] = (measured - expected) * rate_hz;
  sheet.add(name, std::abs(measured - expected), std::move(detail));
}

// The normalised step response beside the closed form's, from the sample before the step.
nlohmann::json step_detail(std::span<const double> response, const an::StepMeasurement& m, const an::Segment& step,
                           const ClosedForm& c, double rate_hz) {
  const double settle = std::isnan(c.step.settling_time_s) ? 0.0 : c.step.settling_time_s;
  const std::size_t n = std::min<std::size_t>({step.end - step.begin, static_cast<std::size_t>(2.0 * settle * rate_hz) + 20, 1000});
  const auto expected = c.loop ? fl::step_response(*c.loop, n) : std::vector<double>();
  nlohmann::json t = nlohmann::json::array(), measured = nlohmann::json::array(), closed = nlohmann::json::array();
  for (std::size_t j = 0; j <= n; ++j) {  // j = 0 is the sample before the step (t = -T_s)
    t.push_back((static_cast<double>(j) - 1.0) / rate_hz);
    measured.push_back((response[step.begin + j - 1] - m.initial) / (m.final - m.initial));
    closed.push_back(j == 0 ? 0.0 : expected.empty() ? NAN : expected[j - 1] / c.dc);
  }
  return {{"t_s", t}, {"measured", measured}, {"expected", closed}, {"initial", m.initial}, {"final", m.final}};
}

void score_dynamics(const ScoreInput& in, const Series& s, MetricSheet& sheet) {
  const ClosedForm c = closed_form(in);
  score_closed_form(in, c, sheet);
  if (!in.source.dynamics) {
    for (const char* m : kMeasuredDynamics) sheet.explain_absent(m, "the scenario states no [dynamics] test signal");
    return;
  }
  const DynamicsTest& test = *in.source.dynamics;
  const double rate = in.source.rate_hz;
  const std::size_t n = test.signal.rate.size();
  const std::span<const double> output(s.filtered.data() + test.start, n);
  std::vector<double> baseline(n);  // the bias and trend the board was configured with
  for (std::size_t i = 0; i < n; ++i) baseline[i] = in.calibration.trend_at(static_cast<double>(test.start + i) / rate);
  an::DynamicsMeasurement m;
  try {
    m = an::measure_dynamics(output, baseline, test.signal);
  } catch (const std::invalid_argument& e) {
    for (const char* name : kMeasuredDynamics) sheet.not_measured(name, e.what());
    return;
  }
  const std::vector<double> response = an::signal_response(output, baseline);
  const an::Segment* constant = nullptr;
  const an::Segment* step = nullptr;
  for (const auto& seg : test.signal.segments) {
    if (seg.kind == an::Segment::Kind::constant) constant = &seg;
    if (seg.kind == an::Segment::Kind::step) step = &seg;
  }
  auto seconds_at = [&](std::size_t i) { return static_cast<double>(test.start + i) / rate; };

  // DC gain. The detail says whether the plan's settle allowances outlast this design's transient
  // (to 1e-6 of a jump): when they do not, the measured figures differ from the closed form because
  // the filter is too slow for the test, and the error criteria say so.
  nlohmann::json dc_detail = {{"constant_rate", constant->level},
                              {"window_s", {seconds_at(constant->measure_begin), seconds_at(constant->end)}},
                              {"expected", c.dc}};
  if (c.loop) {
    const auto& plan = in.scenario.dynamics->plan;
    const double allowance = plan.sine_hz.empty() ? plan.constant_settle_s : std::min(plan.constant_settle_s, plan.sine_settle_s);
    try {
      const double transient = static_cast<double>(fl::transient_samples(*c.loop, 1e-6)) / rate;
      dc_detail["design_transient_s"] = transient;
      dc_detail["settle_allowance_s"] = allowance;
      dc_detail["allowance_covers_transient"] = allowance >= transient;
    } catch (const std::exception& e) {
      dc_detail["design_transient_s"] = e.what();
    }
  }
  // The tracking error over the whole test window, for the report's tracking figure.
  dc_detail["trace"] = tracking_trace(test.signal.rate, response, test.start);
  sheet.add("dc_gain", m.dc_gain, std::move(dc_detail));
  add_error(sheet, "dc_gain_error", m.dc_gain, c.dc, "dc_gain", rate, false);

  // Step response
  if (!step) {
    for (const char* name : {"rise_time_s", "settling_time_s", "overshoot", "group_delay_s", "rise_time_error_s",
                             "settling_time_error_s", "overshoot_error", "group_delay_error_s"})
      sheet.not_measured(name, "the [dynamics] plan has no step (step_s = 0)");
  } else {
    const auto& st = m.step;
    const bool stepped = st.final != st.initial && std::isfinite(st.final - st.initial);
    const std::string flat = fmt::format("the response does not step: its settled levels before and after the step are "
                                         "both {:.6g} ({})", st.initial, in.source.unit);
    nlohmann::json curve = stepped ? step_detail(response, st, *step, c, rate) : nlohmann::json(nullptr);
    nlohmann::json rise_detail = {{"step", {constant->level, step->level}}, {"step_at_s", seconds_at(step->begin)}};
    if (stepped) rise_detail["step_response"] = std::move(curve);
    add_or_why(sheet, "rise_time_s", st.rise_time_s,
               stepped ? "the normalised response does not cross 10 % and 90 % within the step segment" : flat,
               std::move(rise_detail));
    add_or_why(sheet, "settling_time_s", st.settling_time_s,
               stepped ? fmt::format("the response is still outside +-2 % of its final level at the step segment's end "
                                     "({:g} s after the step)", static_cast<double>(step->end - step->begin) / rate)
                       : flat);
    add_or_why(sheet, "overshoot", st.overshoot, flat);
    add_or_why(sheet, "group_delay_s", st.group_delay_s, flat);
    add_error(sheet, "rise_time_error_s", st.rise_time_s, c.step.rise_time_s, "rise_time_s", rate, true);
    add_error(sheet, "settling_time_error_s", st.settling_time_s, c.step.settling_time_s, "settling_time_s", rate, true);
    add_error(sheet, "overshoot_error", st.overshoot, c.step.overshoot, "overshoot", rate, false);
    add_error(sheet, "group_delay_error_s", st.group_delay_s, c.delay, "group_delay_s", rate, true);
  }

  // Stepped sine: gain and phase per frequency against |H| and arg H
  if (m.sines.empty()) {
    for (const char* name : {"sine_gain_error", "sine_phase_error_deg", "bandwidth_3db_hz"})
      sheet.not_measured(name, "the [dynamics] plan has no stepped sine (sine_hz is empty)");
    return;
  }
  double worst_gain = 0, worst_phase = 0;
  std::vector<double> freqs, expected_gains;
  nlohmann::json per = nlohmann::json::array();
  for (const auto& sm : m.sines) {
    const double g = c.loop ? fl::gain(*c.loop, sm.frequency_hz) : NAN;
    const double ph = c.loop ? deg(fl::phase_rad(*c.loop, sm.frequency_hz)) : NAN;
    const double ge = sm.gain - g, pe = wrap_deg(deg(sm.phase_rad) - ph);
    worst_gain = std::isnan(ge) || std::isnan(worst_gain) ? NAN : std::max(worst_gain, std::abs(ge));
    worst_phase = std::isnan(pe) || std::isnan(worst_phase) ? NAN : std::max(worst_phase, std::abs(pe));
    per.push_back({{"f_hz", sm.frequency_hz}, {"gain", sm.gain}, {"gain_expected", g}, {"gain_error", ge},
                   {"phase_deg", deg(sm.phase_rad)}, {"phase_expected_deg", ph}, {"phase_error_deg", pe},
                   {"periods", sm.periods}, {"samples", sm.samples}});
    freqs.push_back(sm.frequency_hz);
    expected_gains.push_back(g);
  }
  const std::string why_sine = c.loop ? "a stepped-sine fit gave no finite gain or phase" : c.why;
  add_or_why(sheet, "sine_gain_error", worst_gain, why_sine,
             {{"frequencies", per}, {"amplitude", m.sines.empty() ? 0.0 : test.signal.segments.back().amplitude}});
  add_or_why(sheet, "sine_phase_error_deg", worst_phase, why_sine, {{"frequencies", per.size()}});

  // -3 dB bandwidth from the same gains; the closed form's gains on the same grid, interpolated
  // the same way, say what an exact board reads there.
  using B = an::BandwidthEstimate::Bracket;
  nlohmann::json bw = {{"grid_hz", freqs}};
  if (c.loop) {
    const an::BandwidthEstimate on_grid = an::bandwidth_from_gains(freqs, expected_gains, c.dc);
    bw["grid_expected_hz"] = on_grid.bracket == B::within ? nlohmann::json(on_grid.hz) : nlohmann::json(nullptr);
  }
  if (std::isnan(m.dc_gain)) {
    sheet.not_measured("bandwidth_3db_hz", "dc_gain not measured");
  } else if (m.bandwidth.bracket == B::within) {
    sheet.add("bandwidth_3db_hz", m.bandwidth.hz, std::move(bw));
  } else {
    bw["why"] = m.bandwidth.bracket == B::above_grid
                    ? fmt::format("the gain stays above |dc_gain| / sqrt(2) up to the highest stepped-sine frequency, {:g} "
                                  "Hz (a lower bound)", freqs.back())
                    : fmt::format("the gain is already below |dc_gain| / sqrt(2) at the lowest stepped-sine frequency, {:g} "
                                  "Hz (an upper bound)", freqs.front());
    sheet.add("bandwidth_3db_hz", NAN, std::move(bw));
  }
}

// What the board says about itself against what the host knows: [board]'s pinned identity.
void score_identity(const ScoreInput& in, MetricSheet& sheet) {
  const BoardSpec& pinned = in.scenario.board;
  if (pinned.arithmetic)
    sheet.add("board_arithmetic_mismatch", in.board.float_format == *pinned.arithmetic ? 0.0 : 1.0,
              {{"stated", drivers::name(*pinned.arithmetic)}, {"reported", drivers::to_string(in.board.float_format)}});
  if (pinned.board_id)
    sheet.add("board_id_mismatch", in.board.board_id == *pinned.board_id ? 0.0 : 1.0,
              {{"stated", *pinned.board_id}, {"reported", in.board.board_id}});
  if (pinned.firmware_min)
    sheet.add("firmware_below_minimum", in.board.fw_version < *pinned.firmware_min ? 1.0 : 0.0,
              {{"minimum", pinned.firmware_min_text},
               {"reported", fmt::format("{}.{}", in.board.fw_version >> 16, in.board.fw_version & 0xFFFFu)}});
}

// The STATUS after the stream: READY (FAULT only with exactly the faults the model latched),
// next_index = the samples sent, boot_count as at the start, fault_flags = the model's.
void score_end_state(const ScoreInput& in, MetricSheet& sheet) {
  const auto& st = in.capture.end_status;
  if (!st) {
    sheet.not_measured("end_state_mismatch", "no STATUS after the stream (the capture ended early)");
    return;
  }
  const auto* model_faults = sheet.find("modelled_fault_flags");
  const std::uint32_t faults =
      model_faults && std::isfinite(model_faults->value) ? static_cast<std::uint32_t>(model_faults->value) : 0u;
  const auto expected_state = faults ? drivers::BoardState::fault : drivers::BoardState::ready;
  const auto expected_next = static_cast<std::uint32_t>(in.plan.input_words.size() & 0xFFFFFFFFu);
  nlohmann::json wrong = nlohmann::json::array();
  auto check = [&](const char* field, auto reported, auto expected, auto text) {
    if (reported != expected) wrong.push_back({{"field", field}, {"reported", text(reported)}, {"expected", text(expected)}});
  };
  const auto state_text = [](drivers::BoardState b) { return std::string(drivers::name(b)); };
  const auto number = [](std::uint32_t v) { return v; };
  check("state", st->state, expected_state, state_text);
  check("next_index", st->next_index, expected_next, number);
  check("boot_count", st->boot_count, in.capture.boot_count_at_start, number);
  check("fault_flags", st->fault_flags, faults, number);
  nlohmann::json detail = {{"state", drivers::name(st->state)}, {"next_index", st->next_index},
                           {"boot_count", st->boot_count}, {"fault_flags", st->fault_flags}};
  if (!wrong.empty()) detail["wrong"] = wrong;
  sheet.add("end_state_mismatch", static_cast<double>(wrong.size()), std::move(detail));
}

void score_health(const ScoreInput& in, MetricSheet& sheet) {
  const auto& ls = in.capture.stats;
  const double batch = ls.batch_samples ? static_cast<double>(ls.batch_samples) : NAN;
  const double mean = ls.board_cycles_per_batch_mean / batch, worst = ls.board_cycles_per_batch_max / batch;
  sheet.add("cycles_per_sample", mean, {{"batch_samples", ls.batch_samples}});
  sheet.add("cycles_per_sample_worst", worst, {{"batch_cycles_max", ls.board_cycles_per_batch_max}});
  // The clock as the bench knows it, when stated, is what the budget is computed from: a board
  // that claims a faster clock than it has would otherwise lower its own load figure.
  const BoardSpec& pinned = in.scenario.board;
  if (pinned.clock_hz) {
    const double error = std::abs(static_cast<double>(in.board.cpu_hz) - *pinned.clock_hz) / *pinned.clock_hz;
    sheet.add("board_clock_error", error,
              {{"reported_hz", in.board.cpu_hz}, {"stated_hz", *pinned.clock_hz}, {"stated_by", pinned.clock_source}});
  }
  const double clock_hz = pinned.clock_hz ? *pinned.clock_hz : static_cast<double>(in.board.cpu_hz);
  if (clock_hz > 0) {
    const double instructions_per_s = clock_hz / 2.0;  // VC33: one instruction cycle per two clocks
    const nlohmann::json d = {{"rate_hz", in.source.rate_hz}, {"cpu_hz", clock_hz},
                              {"clock", pinned.clock_hz ? "stated by the bench" : "the board's HELLO"}};
    sheet.add("cpu_budget_fraction", mean * in.source.rate_hz / instructions_per_s, d);
    sheet.add("cpu_budget_fraction_worst", worst * in.source.rate_hz / instructions_per_s, d);
  } else {
    sheet.not_measured("cpu_budget_fraction", "the board's HELLO reports no CPU clock (cpu_hz = 0)");
    sheet.not_measured("cpu_budget_fraction_worst", "the board's HELLO reports no CPU clock (cpu_hz = 0)");
  }
  // A reboot after the last reply is a reset too: the STATUS asked after the stream carries
  // another boot_count than the link held.
  const bool rebooted_at_end = in.capture.boot_hello_at_end ||
                               (in.capture.end_status && in.capture.end_status->boot_count != in.capture.boot_count_before_status);
  sheet.add("board_resets", static_cast<double>(ls.board_resets + (rebooted_at_end ? 1 : 0)),
            {{"during_stream", ls.board_resets}, {"after_last_reply", rebooted_at_end}});
  score_end_state(in, sheet);
  if (ls.pacing_samples_per_s > 0) {
    const nlohmann::json d = {{"rate_hz", ls.pacing_samples_per_s}, {"deadline_ms", ls.overrun_deadline_ms},
                              {"batch_samples", ls.batch_samples}, {"window_frames", ls.window_frames}};
    sheet.add("paced_overruns", static_cast<double>(ls.overruns), d);
    sheet.add("paced_worst_lateness_ms", ls.worst_lateness_ms, d);
  } else {
    for (const char* m : {"paced_overruns", "paced_worst_lateness_ms"})
      sheet.explain_absent(m, "the stream was not paced ([link] paced = false)");
  }
  const std::uint32_t at_end = in.capture.end_fault_flags.value_or(0);
  const std::uint32_t flags = ls.board_numeric_flags | at_end;
  sheet.add("numeric_fault_flags", static_cast<double>(flags),
            {{"bits", fault_bit_names(flags)}, {"during_stream", ls.board_numeric_flags}, {"at_end", at_end}});
}

void score_link(const ScoreInput& in, MetricSheet& sheet) {
  const auto& ls = in.capture.stats;
  sheet.add("link_crc_errors", static_cast<double>(ls.crc_errors));
  sheet.add("link_retransmits", static_cast<double>(ls.retransmits));
  sheet.add("link_timeouts", static_cast<double>(ls.timeouts));
  sheet.add("link_resyncs", static_cast<double>(ls.resyncs));
  sheet.add("link_duplicates", static_cast<double>(ls.duplicates));
  sheet.add("link_restarts", static_cast<double>(ls.restarts));
  sheet.add("link_samples_per_second", ls.samples_per_s);
  sheet.add("link_rtt_median_ms", ls.rtt_median_ms);
  sheet.add("link_rtt_p99_ms", ls.rtt_p99_ms);
  if (ls.pacing_samples_per_s > 0)
    sheet.add("link_overruns", static_cast<double>(ls.link_overruns),
              {{"deadline_ms", ls.overrun_deadline_ms}, {"link_worst_lateness_ms", ls.link_worst_lateness_ms}});
  else
    sheet.explain_absent("link_overruns", "the stream was not paced ([link] paced = false)");
}

// A capture the board cut short: only what the stream itself says can be judged.
void score_incomplete(const ScoreInput& in, MetricSheet& sheet) {
  const std::string why = fmt::format("the board's output stops at sample {} of {}: {}", in.capture.valid_samples,
                                      in.plan.input_words.size(), in.capture.stopped);
  score_identity(in, sheet);
  score_health(in, sheet);  // numeric_fault_flags: the ERROR NUMERIC reports before the last reboot
  score_link(in, sheet);
  for (const auto& m : metric_registry())
    if (!sheet.find(m.name)) sheet.explain_absent(m.name, why);
}

void judge_all(const ScoreInput& in, const MetricSheet& sheet, Scores& out) {
  for (const auto& c : in.scenario.acceptance) {
    out.criteria.push_back(judge(c, sheet));
    if (!out.criteria.back().pass) out.failures.push_back(failure_text(out.criteria.back(), sheet));
  }
  out.metrics = sheet.metrics();
}

}  // namespace

Scores score_phase(const ScoreInput& in) {
  Scores out;
  const auto& words = in.plan.input_words;
  if (in.capture.output_words.size() != words.size())
    throw PhaseError(Phase::score, fmt::format("captured {} output words for {} inputs", in.capture.output_words.size(),
                                               words.size()));
  if (!in.capture.stopped.empty()) {
    MetricSheet sheet(in.source.unit);
    score_incomplete(in, sheet);
    judge_all(in, sheet, out);
    if (out.failures.empty())  // a cut-short run never passes: with no criterion to fail it, it is an error
      throw PhaseError(Phase::stream, in.capture.stopped, drivers::ErrorKind::board_reset);
    out.table2 = {NAN, NAN, NAN, NAN, NAN, NAN};
    return out;
  }
  Series s;
  s.raw.resize(words.size());
  s.filtered.resize(words.size());
  for (std::size_t k = 0; k < words.size(); ++k) {
    s.raw[k] = c3x_to_double(words[k]);
    s.filtered[k] = c3x_to_double(in.capture.output_words[k]);
  }
  MetricSheet sheet(in.source.unit);
  sheet.add("exam_seed", static_cast<double>(in.scenario.drawn ? in.scenario.drawn->seed : in.scenario.source.seed),
            {{"exact", in.scenario.drawn ? in.scenario.drawn->seed : in.scenario.source.seed},
             {"source", in.scenario.drawn ? in.scenario.drawn->seed_source : "scenario"},
             {"drawn", [&] {
                nlohmann::json d = nlohmann::json::object();
                if (in.scenario.drawn)
                  for (const auto& [key, value] : in.scenario.drawn->values) d[key] = value;
                return d;
              }()}});
  score_identity(in, sheet);
  score_noise(in, s, sheet, out);
  score_model(in, sheet);
  score_conformance(in, s, sheet, out);
  score_dynamics(in, s, sheet);
  score_health(in, sheet);
  score_link(in, sheet);
  judge_all(in, sheet, out);
  return out;
}

}  // namespace rig::core
