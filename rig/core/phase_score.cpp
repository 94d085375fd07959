// Phase "score": every metric of the registry this run can measure, then the verdict of each
// criterion. Which part of the record each metric uses is stated in the registry (Segment):
// conformance on every sample (the board against its models, nothing estimated), the paper's
// noise figures on the quiet scored samples, the rate signals on the scored segment, health and
// link from the stream. Adding a metric: its registry entry, and one `sheet.add` here.
#include <algorithm>
#include <cmath>
#include <limits>
#include <span>

#include <fmt/format.h>

#include "c3x_float.h"
#include "rig/analysis/allan.hpp"
#include "rig/core/judge.hpp"
#include "rig/core/metric_registry.hpp"
#include "rig/core/phases.hpp"
#include "rig/core/scoring.hpp"
#include "wire.h"

namespace rig::core {
namespace {

namespace an = rig::analysis;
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
    if (!terms.arw.found) detail["why"] = "no slope -1/2 region in the Allan deviation";
    sheet.add(arw, terms.arw.found ? terms.arw.value : std::nan(""), detail);
    if (terms.bias_instability.found) sheet.add(bi, terms.bias_instability.value);
    else sheet.not_measured(bi, "no minimum in the Allan deviation");
  } catch (const std::invalid_argument& e) {
    sheet.not_measured(arw, e.what());
    sheet.not_measured(bi, e.what());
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
  sheet.add("rms_reference_deviation", dev.rms);

  const unsigned format = in.board.float_format;
  if (format != WIRE_FLOAT_C3X && format != WIRE_FLOAT_IEEE32) {
    const std::string why = "no bit-exact model of a double board";
    sheet.not_measured("modelled_mismatch", why);
    sheet.not_measured("convergence_samples", why);
    return;
  }
  dsp::filter::ModelledFilter modelled(in.plan.design.config, format == WIRE_FLOAT_C3X ? dsp::filter::Arithmetic::c3x
                                                                                        : dsp::filter::Arithmetic::ieee32);
  const auto& gain = in.plan.design.gain;
  const unsigned n_state = in.plan.design.n;
  std::size_t mismatches = 0, first_mismatch = 0;
  std::size_t last_outside = std::numeric_limits<std::size_t>::max();  // last sample whose gain is out of tolerance
  bool fixed = false;
  double deviation_now = 0.0;
  for (std::size_t k = 0; k < words.size(); ++k) {
    if (modelled.step(words[k]) != board[k] && mismatches++ == 0) first_mismatch = k;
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
  if (cal.fit)
    sheet.add("model_loglik", cal.fit->loglik,
              {{"name", cal.fit->name()}, {"ar", cal.fit->ar}, {"ma", cal.fit->ma}, {"sigma2", cal.fit->sigma2}});
}

// The rate signals on the scored segment: response = output - (the calibration's bias + trend).
void score_dynamics(const ScoreInput& in, const Series& s, MetricSheet& sheet) {
  const char* names[] = {"tracking_error_rms", "tracking_delay_s", "tracking_gain"};
  if (in.calibration.segments.signals.empty()) {
    for (const char* m : names) sheet.explain_absent(m, "the scenario has no rate signal in the record");
    return;
  }
  const Window scored = in.calibration.segments.scored();
  const double rate = in.source.rate_hz;
  std::vector<double> response(scored.size());
  for (std::size_t i = 0; i < response.size(); ++i) {
    const std::size_t k = scored.begin + i;
    response[i] = s.filtered[k] - in.calibration.trend_at(static_cast<double>(k) / rate);
  }
  const std::span<const double> truth(in.source.signal.data() + scored.begin, scored.size());
  try {
    Tracking tr = tracking(truth, response, rate, static_cast<std::size_t>(5 * rate));
    sheet.add("tracking_error_rms", tr.rms_error, {{"samples", tr.samples}});
    sheet.add("tracking_delay_s", tr.delay_s);
    sheet.add("tracking_gain", tr.gain);
  } catch (const std::invalid_argument& e) {
    for (const char* m : names) sheet.not_measured(m, e.what());
  }
}

void score_health(const ScoreInput& in, MetricSheet& sheet) {
  const auto& ls = in.capture.stats;
  const double batch = ls.batch_samples ? static_cast<double>(ls.batch_samples) : NAN;
  const double mean = ls.board_cycles_per_batch_mean / batch, worst = ls.board_cycles_per_batch_max / batch;
  sheet.add("cycles_per_sample", mean, {{"batch_samples", ls.batch_samples}});
  sheet.add("cycles_per_sample_worst", worst, {{"batch_cycles_max", ls.board_cycles_per_batch_max}});
  if (in.board.cpu_hz > 0) {
    const double instructions_per_s = in.board.cpu_hz / 2.0;  // VC33: one instruction cycle per two clocks
    const nlohmann::json d = {{"rate_hz", in.source.rate_hz}, {"cpu_hz", in.board.cpu_hz}};
    sheet.add("cpu_budget_fraction", mean * in.source.rate_hz / instructions_per_s, d);
    sheet.add("cpu_budget_fraction_worst", worst * in.source.rate_hz / instructions_per_s, d);
  } else {
    sheet.not_measured("cpu_budget_fraction", "the board's HELLO reports no CPU clock (cpu_hz = 0)");
    sheet.not_measured("cpu_budget_fraction_worst", "the board's HELLO reports no CPU clock (cpu_hz = 0)");
  }
  sheet.add("board_resets", static_cast<double>(ls.board_resets));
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
}

// A capture the board cut short: only what the stream itself says can be judged.
void score_incomplete(const ScoreInput& in, MetricSheet& sheet) {
  const std::string why = fmt::format("the board's output stops at sample {} of {}: {}", in.capture.valid_samples,
                                      in.plan.input_words.size(), in.capture.stopped);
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
