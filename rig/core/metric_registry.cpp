// The metric registry (see metric_registry.hpp). The entries are the single source of every
// metric's name, unit, definition and acceptance keys; docs/metrics.md's table is printed from
// them.
#include "rig/core/metric_registry.hpp"

#include <fmt/format.h>

namespace rig::core {
namespace {

using G = MetricGroup;
using U = UnitRule;
using S = Segment;
using B = Bound;

std::vector<MetricDef> build_registry() {
  std::vector<MetricDef> r;
  auto add = [&](MetricDef d) { r.push_back(std::move(d)); };

  // ---- noise: the paper's figures, on the quiet scored samples ----
  add({"variance_reduction", G::noise, U::one, S::quiet,
       "var(raw) / var(filtered): how many times the filter lowers the drift's variance (Table 2)",
       "sample variances (1/(n-1)); detail `ci`: 95 % batch-means interval (20 batches) of the per-batch log ratio, "
       "exponentiated and centred on the whole ratio",
       {{"variance_reduction_min", B::lower}}, 0.1});
  add({"mean_shift", G::noise, U::signal, S::quiet, "mean(filtered) - mean(raw), signed",
       "sample means; detail `signed_ci`: 95 % batch-means interval of the per-batch differences", {}});
  add({"mean_shift_abs", G::noise, U::signal, S::quiet, "abs(`mean_shift`): the filter preserves the mean",
       "the bias the board adds back was estimated on the calibration segment only, so a filter that does not "
       "follow the input shows the calibration's error here",
       {{"mean_shift_max", B::upper}}, 0.1});
  add({"mean_shift_sigma", G::noise, U::one, S::quiet, "abs(`mean_shift`) in standard deviations of the raw input",
       "abs(mean_shift) / sd(raw); detail `signed_ci` in the same unit", {{"mean_shift_sigma_max", B::upper}}, 0.1});
  add({"raw_mean", G::noise, U::signal, S::quiet, "mean of the input (Table 2 \"mean\", original)", "sample mean", {}});
  add({"filtered_mean", G::noise, U::signal, S::quiet, "mean of the board's output (Table 2 \"mean\", filtered)",
       "sample mean", {}});
  add({"raw_variance", G::noise, U::signal_squared, S::quiet, "variance of the input (Table 2 \"variance\")",
       "sample variance (1/(n-1))", {}});
  add({"filtered_variance", G::noise, U::signal_squared, S::quiet, "variance of the board's output",
       "sample variance (1/(n-1))", {}});
  add({"raw_covariance", G::noise, U::signal_squared, S::quiet, "lag-1 autocovariance of the input (Table 2 \"covariance\")",
       "(1/n) sum (x_k - mean)(x_{k-1} - mean): our reading of the covariance Table 2 does not define", {}});
  add({"filtered_covariance", G::noise, U::signal_squared, S::quiet, "lag-1 autocovariance of the board's output",
       "as `raw_covariance`", {}});
  add({"raw_arw", G::noise, U::angle_random_walk, S::quiet, "angle random walk of the input",
       "overlapping Allan deviation (octave taus) of the longest quiet stretch, slope -1/2 line read at tau = 1 s "
       "(docs/allan.md); NaN without a -1/2 region; detail `tau`, `adev`, `read_off` (point, slope, tau_s, adev "
       "of each slope line read)",
       {}});
  add({"filtered_arw", G::noise, U::angle_random_walk, S::quiet, "angle random walk of the board's output",
       "as `raw_arw`", {}});
  add({"raw_bias_instability", G::noise, U::signal, S::quiet, "bias instability of the input",
       "first flat minimum of the Allan deviation / 0.664 (longest quiet stretch; docs/allan.md: the global minimum is in the detail); NaN where the curve has no floor", {}});
  add({"filtered_bias_instability", G::noise, U::signal, S::quiet, "bias instability of the board's output",
       "as `raw_bias_instability`", {}});
  // What matters once the rate is integrated into angle: the Allan terms of the output against the
  // input's. A linear filter scales the spectrum near 0 Hz by its DC gain squared, so these ratios
  // read about the DC gain wherever the term is read well beyond the filter's time constant: a
  // filter that passes the rate (DC gain 1) leaves them near 1 however far the variance falls.
  add({"arw_ratio", G::noise, U::one, S::quiet,
       "angle random walk of the board's output over the input's: `filtered_arw` / `raw_arw`",
       "both read as `raw_arw` on the same longest quiet stretch; about the filter's DC gain (the -1/2 line lies "
       "beyond the filter's time constant): below 1 only for a filter that also lowers the rate; NaN when either is "
       "not measured; detail `raw`, `filtered`",
       {{"arw_ratio_max", B::upper}}, 0.05});
  add({"bias_instability_ratio", G::noise, U::one, S::quiet,
       "bias instability of the board's output over the input's: `filtered_bias_instability` / "
       "`raw_bias_instability`",
       "both read as `raw_bias_instability` on the same longest quiet stretch; about the DC gain, as `arw_ratio`; "
       "NaN when either curve has no flat minimum; detail `raw`, `filtered`",
       {{"bias_instability_ratio_max", B::upper}}, 0.05});
  add({"truth_mean_error", G::noise, U::signal, S::quiet,
       "synthesized sources: abs(mean(filtered - truth)), truth = the true bias + trend + rate signal",
       "the synthesis knows the truth exactly; the drift realisation's own mean counts as error",
       {{"truth_mean_error_max", B::upper}}, 0.1, true, Needs::truth});
  add({"raw_truth_rms_error", G::noise, U::signal, S::quiet, "synthesized sources: RMS(raw - truth), the drift the input carries",
       "truth as `truth_mean_error`", {}, 0.0, true, Needs::truth});
  add({"filtered_truth_rms_error", G::noise, U::signal, S::quiet,
       "synthesized sources: RMS(filtered - truth), the drift left in the output", "truth as `truth_mean_error`", {}, 0.0,
       true, Needs::truth});

  // ---- model: what the calibration segment gave ----
  add({"calibration_bias", G::model, U::signal, S::calibration,
       "the bias the board was configured with (removed before filtering, added back after)",
       "c0 of the polynomial trend fitted to the calibration segment (mean and F-tested trend, docs/analysis.md)", {}});
  add({"calibration_bias_error", G::model, U::signal, S::calibration,
       "synthesized sources: abs(`calibration_bias` - the true bias)", "the synthesis spec's bias is the truth",
       {{"calibration_bias_error_max", B::upper}}, 0.1, true, Needs::truth});
  add({"trend_degree", G::model, U::one, S::calibration, "degree of the polynomial trend removed",
       "sequential F-test (docs/analysis.md); detail: coefficients (u, u/s, u/s^2), method", {}});
  add({"exam_seed", G::model, U::one, S::design, "the run's seed: synthesis and [exam] draws",
       "the scenario's fixed seed, `rig run --seed`, or drawn per run; detail `exact` (the integer), `source`, "
       "`drawn` (each [exam] value); `rig run --seed N` reproduces the run's words", {}});
  add({"filter_q", G::model, U::signal_squared, S::calibration, "Q (= sigma_a^2) the filter was configured with",
       "the scenario's rule: the model's innovation variance or a stated value; detail: the model", {}});
  add({"filter_r", G::model, U::signal_squared, S::calibration, "R the filter was configured with",
       "the scenario's rule (ratio x Q, a value, or the model's one-step residual variance); detail: the rule", {}});
  add({"model_loglik", G::model, U::nats, S::calibration, "exact log-likelihood of the fitted model",
       "when the scenario fits its model (`model = \"fit\"`): exact ML on the detrended calibration segment; "
       "detail: name, ar, ma, sigma2, standard errors, converged, Newton decrement, ridge note",
       {}});
  add({"fit_fallback", G::model, U::one, S::calibration,
       "1 when the stated order (`fit`) did not converge or was refused and `fit_fallback` chose the model, else 0",
       "when the scenario fits its model: detail `stated`, `used`, `rule`, `reason`, and each candidate order "
       "(converged, loglik, BIC, residual variance, why not)",
       {}});

  // ---- conformance: the board against the host's models of it, every sample ----
  add({"max_reference_deviation", G::conformance, U::signal, S::whole,
       "max abs(filtered - reference), reference = the host's double-precision run of the same filter core",
       "on the same input words; detail `worst_index`, `board`, `reference`", {{"reference_deviation_max", B::upper}},
       0.1});
  add({"rms_reference_deviation", G::conformance, U::signal, S::whole, "RMS(filtered - reference)",
       "as `max_reference_deviation`; detail `mean` (signed mean of filtered - reference), `mean_ulp` (the same in "
       "single-precision ULPs of the reference: a C3x board truncates, about -0.5)",
       {{"reference_rms_max", B::upper}}, 0.1});
  add({"modelled_mismatch", G::conformance, U::samples, S::whole,
       "output words that differ from the host's bit-exact model of the board's arithmetic",
       "C3x or IEEE single model of the arithmetic the scenario accepts (`[board] arithmetic`), else of the board's "
       "HELLO float format; 0 = the board computed exactly what the model says; not measured for a double board; "
       "detail `first_index`",
       {{"modelled_mismatch_max", B::upper}}, 0.0});
  add({"modelled_fault_flags", G::conformance, U::bitmask, S::whole,
       "numeric fault bits the bit-exact model latched on the same input",
       "what a board that matches the model bit for bit latches too (bits as `numeric_fault_flags`)", {}});

  // ---- dynamics: the [dynamics] test signal on the scored segment, against the closed form ----
  // Measured on the board's response = output - (the configured bias and trend); the expectation
  // is the closed form of the design the board was configured with (kf_response.hpp). Methods and
  // accuracy: docs/filter.md, "Dynamic response".
  add({"fault_flags_disagreement", G::conformance, U::bitmask, S::whole,
       "fault bits where the board and its bit-exact model disagree: a fault the model latched that the board hides, "
       "or one the board reports that the model never latched",
       "(STATUS fault_flags at the end XOR `modelled_fault_flags`) OR (ERROR NUMERIC bits the model never latched) OR "
       "(the model's bits when it latched some and no ERROR NUMERIC came during the stream: the protocol requires one); "
       "detail `hidden`, `unexplained`, `error_numeric_missing`", {{"fault_flags_disagreement_equals", B::equal}}, 0.0});
  add({"board_arithmetic_mismatch", G::conformance, U::one, S::stream,
       "1 when the board's HELLO float_format is not the arithmetic the scenario accepts, else 0",
       "HELLO float_format against `[board] arithmetic`; the host's models are always the stated arithmetic's",
       {}, 0.0, true, Needs::nothing, "[board] arithmetic"});
  add({"board_id_mismatch", G::conformance, U::one, S::stream, "1 when HELLO board_id is not the stated one, else 0",
       "HELLO board_id against `[board] board_id`", {}, 0.0, true, Needs::nothing, "[board] board_id"});
  add({"firmware_below_minimum", G::conformance, U::one, S::stream,
       "1 when HELLO fw_version is below the stated minimum, else 0", "HELLO fw_version against `[board] firmware_min`",
       {}, 0.0, true, Needs::nothing, "[board] firmware_min"});
  add({"dc_gain", G::dynamics, U::one, S::signal,
       "DC gain: the board's mean response to a constant rate over that rate",
       "mean of the response over the constant segment's settled window / `constant_rate` "
       "(rig::analysis::measure_dc_gain); detail: window, rate",
       {{"dc_gain_min", B::lower}, {"dc_gain_max", B::upper}}, 0.01});
  add({"dc_gain_expected", G::dynamics, U::one, S::design, "DC gain of the configured filter, closed form",
       "H(1) = Z (I - F)^-1 K, F = (I - K Z) T, K the design's steady-state gain (dsp::filter::dc_gain); detail "
       "`finding`: what it means for a constant rate, in words",
       {{"dc_gain_expected_min", B::lower}, {"dc_gain_expected_max", B::upper}}, 0.01});
  add({"dc_gain_error", G::dynamics, U::one, S::signal, "abs(`dc_gain` - `dc_gain_expected`)",
       "the board against the closed form of its own configuration; detail `signed`", {{"dc_gain_error_max", B::upper}},
       0.1});
  add({"rise_time_s", G::dynamics, U::seconds, S::signal, "10-90 % rise time of the step response",
       "the step constant_rate -> step_rate normalised by the two settled levels, crossings interpolated linearly, the "
       "sample before the step at t = -T_s (rig::analysis::measure_step); detail `step_response`: measured and "
       "closed-form normalised response against t",
       {{"rise_time_max_s", B::upper}}, 0.1});
  add({"rise_time_expected_s", G::dynamics, U::seconds, S::design, "10-90 % rise time of the configured filter, closed form",
       "dsp::filter::step_figures, the same convention", {}});
  add({"rise_time_error_s", G::dynamics, U::seconds, S::signal, "abs(`rise_time_s` - `rise_time_expected_s`)",
       "detail `signed`, `samples` (in sample periods)", {{"rise_time_error_max_s", B::upper}}, 0.1});
  add({"settling_time_s", G::dynamics, U::seconds, S::signal, "settling time of the step response into +-2 % for good",
       "as `rise_time_s`; NaN when still outside the band at the step segment's end", {{"settling_time_max_s", B::upper}},
       0.1});
  add({"settling_time_expected_s", G::dynamics, U::seconds, S::design, "settling time (+-2 %) of the configured filter, closed form",
       "dsp::filter::step_figures", {}});
  add({"settling_time_error_s", G::dynamics, U::seconds, S::signal,
       "abs(`settling_time_s` - `settling_time_expected_s`)", "detail `signed`, `samples`",
       {{"settling_time_error_max_s", B::upper}}, 0.1});
  add({"overshoot", G::dynamics, U::one, S::signal, "overshoot of the step response, a fraction of the step",
       "max(0, max v - 1) over the step segment, v the normalised response", {{"overshoot_max", B::upper}}, 0.1});
  add({"overshoot_expected", G::dynamics, U::one, S::design, "overshoot of the configured filter, closed form",
       "dsp::filter::step_figures", {}});
  add({"overshoot_error", G::dynamics, U::one, S::signal, "abs(`overshoot` - `overshoot_expected`)", "detail `signed`",
       {{"overshoot_error_max", B::upper}}, 0.1});
  add({"group_delay_s", G::dynamics, U::seconds, S::signal, "low-frequency group delay, from the step response",
       "T_s sum_{j>=0} (1 - v(j)) over the step segment: the centroid of the impulse response", {{"group_delay_max_s", B::upper}},
       0.1});
  add({"group_delay_expected_s", G::dynamics, U::seconds, S::design, "low-frequency group delay of the configured filter, closed form",
       "Z (I-F)^-1 F (I-F)^-1 K / H(1) T_s (dsp::filter::group_delay_low_s)", {}});
  add({"group_delay_error_s", G::dynamics, U::seconds, S::signal, "abs(`group_delay_s` - `group_delay_expected_s`)",
       "detail `signed`, `samples`; a board one sample late reads exactly one sample period more",
       {{"group_delay_error_max_s", B::upper}}, 0.1});
  add({"sine_gain_error", G::dynamics, U::one, S::signal,
       "worst abs(measured gain - closed-form gain abs(H(f))) over the stepped-sine frequencies",
       "least-squares sine fit of response and input over whole periods of each burst (rig::analysis::measure_sine); "
       "detail `frequencies`: per frequency f_hz, gain, gain_expected, phase_deg, phase_expected_deg, periods",
       {{"sine_gain_error_max", B::upper}}, 0.1});
  add({"sine_phase_error_deg", G::dynamics, U::degrees, S::signal,
       "worst abs(measured phase - closed-form phase arg H(f)) over the stepped-sine frequencies",
       "as `sine_gain_error`; differences wrapped into (-180, 180] deg", {{"sine_phase_error_max_deg", B::upper}}, 0.1});
  add({"bandwidth_3db_hz", G::dynamics, U::hertz, S::signal, "-3 dB bandwidth from the stepped-sine gains",
       "first frequency whose gain is <= abs(dc_gain) / sqrt(2), interpolated in (ln f, dB) with the one before "
       "(rig::analysis::bandwidth_from_gains); NaN when the grid does not bracket it; detail: the same interpolation "
       "on the closed-form gains (`grid_expected_hz`)",
       {{"bandwidth_3db_min_hz", B::lower}, {"bandwidth_3db_max_hz", B::upper}}, 0.05});
  add({"bandwidth_3db_expected_hz", G::dynamics, U::hertz, S::design, "-3 dB bandwidth of the configured filter, closed form",
       "lowest f in (0, Nyquist] with abs(H) = abs(H(1)) / sqrt(2) (dsp::filter::bandwidth_3db); NaN when never reached "
       "below Nyquist; detail `curve`: gain and phase on a log grid up to Nyquist",
       {{"bandwidth_3db_expected_min_hz", B::lower}, {"bandwidth_3db_expected_max_hz", B::upper}}, 0.05});

  // ---- health: the board's own figures during the stream ----
  add({"cycles_per_sample", G::health, U::cycles, S::stream, "board CPU cycles per sample, mean over the batches",
       "sum of FILTERED.cycles / samples filtered (the emulator models C3x instruction cycles)",
       {{"cycles_per_sample_max", B::upper}}, 0.1});
  add({"cycles_per_sample_worst", G::health, U::cycles, S::stream, "board CPU cycles per sample in the worst batch",
       "max FILTERED.cycles / the batch size", {{"cycles_per_sample_worst_max", B::upper}}, 0.1});
  add({"cpu_budget_fraction", G::health, U::one, S::stream,
       "share of the board's instruction rate the filter uses at the scenario's sample rate, mean",
       "cycles_per_sample x rate_hz / (cpu_hz / 2): cpu_hz the bench's (`[board] clock_hz`, rig.toml "
       "`board_clock_hz`), else the board's HELLO; a VC33 executes one instruction per two clocks; NaN without a clock",
       {{"cpu_budget_fraction_max", B::upper}}, 0.1});
  add({"cpu_budget_fraction_worst", G::health, U::one, S::stream, "as `cpu_budget_fraction`, for the worst batch",
       "cycles_per_sample_worst x rate_hz / (cpu_hz / 2)", {{"cpu_budget_fraction_worst_max", B::upper}}, 0.1});
  add({"board_clock_error", G::health, U::one, S::stream,
       "relative difference between the CPU clock the board reports and the one the bench states",
       "abs(HELLO cpu_hz - stated) / stated, stated by `[board] clock_hz` or rig.toml `board_clock_hz`; the criterion "
       "is <= `[board] clock_tolerance` (default 1e-3), and the CPU budget is then computed from the stated clock",
       {}, 0.0, true, Needs::nothing, "[board] clock_hz"});
  add({"cycles_below_floor", G::health, U::frames, S::stream,
       "batches whose reported cycle count is below what their arithmetic needs (0 included): implausible",
       "FILTERED cycles < ceil(modelled C3x cycles of the batch / 2): the cycle model counts a straight-line routine "
       "without parallel instructions, and no routine does the same arithmetic in under half of it (two operations a "
       "cycle at best); C3x arithmetic only; detail `first`", {{"cycles_below_floor_max", B::upper}}, 0.0});
  add({"end_state_mismatch", G::health, U::fields, S::stream,
       "fields of the STATUS after the stream that are not what a correct board holds",
       "state READY (FAULT exactly when the model latched a fault), next_index = samples sent (mod 2^32), boot_count "
       "= HELLO's before the stream, fault_flags = `modelled_fault_flags`; detail `wrong`",
       {{"end_state_mismatch_max", B::upper}}, 0.0});
  add({"board_resets", G::health, U::resets, S::stream, "times the board rebooted during the stream or after its last reply",
       "boot_count changes seen by the link, plus one when the STATUS after the stream carries another boot_count; "
       "each during the stream is repaired by reconfiguring and restarting from sample 0, at most "
       "twice; a third ends the capture there and every sample figure is then not measured",
       {{"board_resets_max", B::upper}}, 0.0});
  add({"numeric_fault_flags", G::health, U::bitmask, S::stream,
       "numeric fault bits the board latched: 1 overflow, 2 underflow, 4 non-finite, 8 S <= 0 (update skipped), "
       "16 not configured",
       "ERROR NUMERIC reports during the stream OR STATUS fault_flags asked at its end; detail: the bit names",
       {{"numeric_fault_flags_equals", B::equal}}, 0.0});
  add({"paced_overruns", G::health, U::frames, S::stream,
       "paced stream ([link] paced = true): batches whose reply came later than the overrun deadline after their due time",
       "drivers LinkStats::overruns; a batch is due when its first sample would arrive from the gyro (first_index / "
       "rate_hz after the start); deadline `[link] overrun_deadline_ms`, by default the window's span (window x batch / "
       "rate): a later reply holds back the stream; not measured unpaced; late batches the link delayed (retransmissions) "
       "are `link_overruns`, not the board's",
       {{"paced_overruns_max", B::upper}}, 0.0});
  add({"paced_worst_lateness_ms", G::health, U::milliseconds, S::stream,
       "paced stream: the latest reply after its batch's due time, of the batches the link did not delay",
       "drivers LinkStats::worst_lateness_ms",
       {{"paced_worst_lateness_max_ms", B::upper}}, 0.1});
  add({"convergence_samples", G::health, U::samples, S::whole,
       "samples after the reset until the gain stays within 1e-3 (every component) of the design's steady-state gain",
       "the board does not report its gain: read from the host's bit-exact model of the board and claimed only when "
       "the board's output equals that model on every sample (`modelled_mismatch` = 0), else NaN",
       {{"convergence_samples_max", B::upper}}, 0.1});

  // ---- link: what the link repaired, and its speed ----
  add({"link_crc_errors", G::link, U::frames, S::stream, "frames from the board that failed their CRC",
       "drivers LinkStats; the full statistics are in the run's `link_stats`", {}});
  add({"link_retransmits", G::link, U::frames, S::stream, "SAMPLES frames sent more than once", "drivers LinkStats", {}});
  add({"link_timeouts", G::link, U::events, S::stream, "retransmit timer expiries", "drivers LinkStats", {}});
  add({"link_resyncs", G::link, U::events, S::stream, "decoder resynchronisations (CRC and framing errors)",
       "drivers LinkStats", {}});
  add({"link_duplicates", G::link, U::frames, S::stream, "FILTERED replies for a batch already held (dropped)",
       "drivers LinkStats", {}});
  add({"link_restarts", G::link, U::restarts, S::stream, "restarts of the stream from sample 0 after a board reset",
       "drivers LinkStats", {}});
  add({"link_samples_per_second", G::link, U::samples_per_second, S::stream, "sustained end-to-end rate of the stream",
       "samples / stream duration", {{"samples_per_second_min", B::lower}}, 0.1});
  add({"link_rtt_median_ms", G::link, U::milliseconds, S::stream, "median round trip of first transmissions",
       "SAMPLES written -> its FILTERED decoded (Karn's rule)", {}});
  add({"link_rtt_p99_ms", G::link, U::milliseconds, S::stream, "99th percentile round trip", "as `link_rtt_median_ms`", {}});
  add({"link_overruns", G::link, U::frames, S::stream,
       "paced stream: batches later than the overrun deadline because of the link (not the board's `paced_overruns`)",
       "drivers LinkStats::link_overruns: a late batch delivered by a retransmission, or sent late only because the window "
       "waited for such a batch and then answered within the deadline; more than 10 % of the batches end the run as an "
       "infrastructure error, the link cannot carry the pace (docs/link.md); not measured unpaced",
       {}});
  return r;
}

// Rate units: "A/s" or "A/h" (A the angle, e.g. deg or rad).
std::optional<std::pair<std::string, char>> rate_unit(std::string_view u) {
  const auto slash = u.rfind('/');
  if (slash == std::string_view::npos || slash == 0 || slash + 2 != u.size()) return std::nullopt;
  const char per = u.back();
  if (per != 's' && per != 'h') return std::nullopt;
  return std::make_pair(std::string(u.substr(0, slash)), per);
}

bool needs_parentheses(std::string_view u) { return u.find_first_of("/*^ ()") != std::string_view::npos; }

}  // namespace

std::string_view to_string(MetricGroup g) noexcept {
  switch (g) {
    case G::conformance: return "conformance";
    case G::noise: return "noise";
    case G::dynamics: return "dynamics";
    case G::health: return "health";
    case G::link: return "link";
    case G::model: return "model";
  }
  return "?";
}

std::string_view to_string(Segment s) noexcept {
  switch (s) {
    case S::whole: return "whole record";
    case S::calibration: return "calibration";
    case S::scored: return "scored";
    case S::quiet: return "quiet scored";
    case S::signal: return "scored, signals";
    case S::stream: return "stream";
    case S::design: return "closed form";
  }
  return "?";
}

std::string_view to_string(Needs n) noexcept {
  switch (n) {
    case Needs::nothing: return "";
    case Needs::truth: return "a synthesized source (the truth)";
  }
  return "?";
}

std::string_view to_string(Comparator c) noexcept {
  switch (c) {
    case Comparator::at_least: return ">=";
    case Comparator::at_most: return "<=";
    case Comparator::within: return "within";
    case Comparator::equal: return "==";
  }
  return "?";
}

Unit unit_for(UnitRule rule, std::string_view u) {
  switch (rule) {
    case U::one: return {"1"};
    case U::signal: return {std::string(u)};
    case U::signal_squared: return {needs_parentheses(u) ? fmt::format("({})^2", u) : fmt::format("{}^2", u)};
    case U::angle_random_walk:
      // N = adev(tau) sqrt(tau) at tau = 1 s is in u*sqrt(s); for a rate u = A/s that is A/sqrt(s)
      // = 60 A/sqrt(h); for u = A/h it is A sqrt(s)/h = A/(60 sqrt(h)).
      if (auto r = rate_unit(u)) return {r->first + "/sqrt(h)", r->second == 's' ? 60.0 : 1.0 / 60.0};
      return {needs_parentheses(u) ? fmt::format("({})*sqrt(s)", u) : fmt::format("{}*sqrt(s)", u)};
    case U::seconds: return {"s"};
    case U::hertz: return {"Hz"};
    case U::degrees: return {"deg"};
    case U::cycles: return {"cycles"};
    case U::samples: return {"samples"};
    case U::resets: return {"resets"};
    case U::restarts: return {"restarts"};
    case U::frames: return {"frames"};
    case U::events: return {"events"};
    case U::fields: return {"fields"};
    case U::samples_per_second: return {"samples/s"};
    case U::milliseconds: return {"ms"};
    case U::nats: return {"nats"};
    case U::bitmask: return {"bitmask"};
  }
  return {"?"};
}

std::string_view unit_rule_text(UnitRule rule) noexcept {
  switch (rule) {
    case U::signal: return "u";
    case U::signal_squared: return "u^2";
    case U::angle_random_walk: return "A/sqrt(h) for u = A/s";
    default: return "";
  }
}

const std::vector<MetricDef>& metric_registry() {
  static const std::vector<MetricDef> registry = build_registry();
  return registry;
}

const MetricDef* find_metric(std::string_view name) noexcept {
  for (const auto& m : metric_registry())
    if (m.name == name) return &m;
  return nullptr;
}

std::optional<KeyRef> find_acceptance_key(std::string_view key) noexcept {
  for (const auto& m : metric_registry())
    for (const auto& k : m.keys)
      if (k.key == key) return KeyRef{&m, k.bound};
  return std::nullopt;
}

const std::vector<RetiredKey>& retired_acceptance_keys() {
  static constexpr std::string_view kTracking =
      "retired: the tracking figures (a cross-covariance lag searched in whole samples, which read a delay of 0 on "
      "every run, and a gain at that lag); state a [dynamics] test signal and limit the dynamics metrics, measured and "
      "against the configured filter's closed form: dc_gain_min, dc_gain_error_max, group_delay_error_max_s, "
      "settling_time_error_max_s, sine_gain_error_max, sine_phase_error_max_deg, ... (docs/metrics.md)";
  static const std::vector<RetiredKey> keys = {
      {"link_errors_max",
       "retired: it limited link_unrecovered_errors, the constant 0 (a stream that loses data aborts the run, exit 2); "
       "it no longer states a criterion. Board health: board_resets_max, numeric_fault_flags_equals, "
       "cpu_budget_fraction_worst_max (docs/metrics.md)",
       true},
      {"tracking_error_max", kTracking},
      {"tracking_delay_max_s", kTracking},
      {"tracking_gain_min", kTracking},
      {"tracking_gain_max", kTracking},
  };
  return keys;
}

const RateFidelityRule& rate_fidelity_rule() {
  static const RateFidelityRule rule = {
      {"variance_reduction", "mean_shift_abs", "mean_shift_sigma", "truth_mean_error", "arw_ratio",
       "bias_instability_ratio"},
      {{true, "dc_gain_min", "the DC gain measured on the board's output"},
       {true, "bandwidth_3db_min_hz", "the -3 dB bandwidth measured on the board's output"},
       {false, "dc_gain_expected_min", "the closed-form DC gain of the configured filter"}},
      "rate_fidelity_waiver",
  };
  return rule;
}

std::string metrics_markdown() {
  std::string o;
  o += "| metric | group | unit (u = deg/s) | computed on | limited by | definition; how |\n";
  o += "|---|---|---|---|---|---|\n";
  for (const auto& m : metric_registry()) {
    std::string unit = unit_for(m.unit, kDefaultSignalUnit).text;
    const auto rule = unit_rule_text(m.unit);
    if (!rule.empty()) unit += fmt::format(" ({})", rule);
    std::string keys;
    for (const auto& k : m.keys) {
      const char* how = k.bound == Bound::lower ? ">=" : k.bound == Bound::upper ? "<=" : "==";
      keys += fmt::format("{}`{}` ({})", keys.empty() ? "" : ", ", k.key, how);
    }
    if (!m.pinned_by.empty()) keys = fmt::format("`{}` (states it)", m.pinned_by);
    if (keys.empty()) keys = "informational";
    else if (m.marginal_fraction > 0) keys += fmt::format("; marginal within {:g} %", 100 * m.marginal_fraction);
    o += fmt::format("| `{}` | {} | {} | {} | {} | {}; {} |\n", m.name, to_string(m.group), unit, to_string(m.segment),
                     keys, m.definition, m.computation);
  }
  // The rate-fidelity companions (rate_fidelity_rule): what the scenario loader requires beside a
  // noise criterion.
  const RateFidelityRule& rule = rate_fidelity_rule();
  std::string guarded;
  for (const auto& g : rule.guarded) {
    const MetricDef* m = find_metric(g);
    for (const auto& k : m ? m->keys : std::vector<AcceptanceKey>{})
      guarded += fmt::format("{}`{}`", guarded.empty() ? "" : ", ", k.key);
  }
  o += fmt::format("\nRate fidelity: a filter that blocks the rate passes a noise criterion too ({}), so a scenario that "
                   "states one must also state, with a limit > 0:\n\n", guarded);
  o += "| when the scenario | it states | which bounds |\n|---|---|---|\n";
  for (const auto& c : rule.companions)
    o += fmt::format("| {} | `{}` | {} |\n", c.with_dynamics ? "has a `[dynamics]` test signal" : "has no `[dynamics]` test signal",
                     c.key, c.what);
  o += fmt::format("\nor give its reason, `[acceptance] {} = \"why\"` (printed by `rig scenario check` and `rig run`); the "
                   "scenario loader refuses it otherwise (docs/scenarios.md \"Rate fidelity\").\n",
                   rule.waiver_key);
  return o;
}

}  // namespace rig::core
