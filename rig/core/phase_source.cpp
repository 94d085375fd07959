// Phase "source": the record the board is fed. A synthesized record (analysis/synth, a portable
// generator) or a replayed one (analysis/record_io), plus the scenario's rate signals.
#include <algorithm>
#include <cmath>

#include <fmt/format.h>

#include "rig/analysis/model_file.hpp"
#include "rig/analysis/record_io.hpp"
#include "rig/analysis/synth.hpp"
#include "rig/core/phases.hpp"
#include "rig/support/input_limits.hpp"

#include "c3x_float.h"

namespace rig::core {
namespace {

namespace an = rig::analysis;

double signal_at(const SignalSpec& s, double t) {
  if (t < s.start_s) return 0.0;
  const double dt = t - s.start_s;
  switch (s.kind) {
    case SignalSpec::Kind::Step:
      return (s.duration_s > 0 && dt >= s.duration_s) ? 0.0 : s.amplitude;
    case SignalSpec::Kind::Ramp:
      return s.amplitude * std::min(dt / s.duration_s, 1.0);
    case SignalSpec::Kind::Sine:
      if (s.duration_s > 0 && dt >= s.duration_s) return 0.0;
      return s.amplitude * std::sin(2.0 * M_PI * s.frequency_hz * dt);
  }
  return 0.0;
}

// The [dynamics] test signal from start_s on, added to `signal` (one value per record sample).
// The plan's own checks need the rate, known only now (a replayed record's comes from its file).
DynamicsTest place_dynamics(const Scenario& sc, double rate_hz, std::vector<double>& signal) {
  const DynamicsSpec& spec = *sc.dynamics;
  const std::string where = fmt::format("{}:{}: dynamics", sc.file.string(), spec.line);
  an::DynamicsPlan plan = spec.plan;
  plan.rate_hz = rate_hz;
  // The plan's length in seconds first: a duration far beyond the record (say 1e12 s) must be
  // refused before any sample is allocated for it.
  double planned_s = plan.lead_in_s + plan.constant_s + plan.step_s;
  for (double f : plan.sine_hz)
    planned_s += plan.sine_settle_s + std::ceil(std::max(plan.sine_periods, plan.sine_measure_s * f)) / f;
  const double record_s = static_cast<double>(signal.size()) / rate_hz;
  if (!(spec.start_s + planned_s <= 2.0 * record_s + 10.0))  // the exact check follows, once its samples are known
    throw PhaseError(Phase::source, fmt::format("{}: the test signal runs about {:g} s from start_s = {:g} s, past the "
                                                "record's end at {:g} s: add samples or shorten it",
                                                where, planned_s, spec.start_s, record_s));
  DynamicsTest test;
  try {
    test.signal = an::make_test_signal(plan);
  } catch (const std::invalid_argument& e) {
    // "DynamicsPlan.constant_settle_s = 6: must be shorter than constant_s = 5" -> the scenario's key
    std::string what = e.what();
    if (what.rfind("DynamicsPlan.", 0) == 0) what = what.substr(13);
    throw PhaseError(Phase::source, fmt::format("{}.{} (at {:g} Hz)", where, what, rate_hz));
  }
  const double first = std::ceil(spec.start_s * rate_hz - 1e-9);
  const double n = static_cast<double>(signal.size());
  if (first + static_cast<double>(test.signal.rate.size()) > n)
    throw PhaseError(Phase::source,
                     fmt::format("{}: the test signal runs {:g} s from start_s = {:g} s, to {:g} s, past the record's end "
                                 "at {:g} s ({} samples at {:g} Hz): add samples or start it earlier",
                                 where, static_cast<double>(test.signal.rate.size()) / rate_hz, spec.start_s,
                                 first / rate_hz + static_cast<double>(test.signal.rate.size()) / rate_hz, n / rate_hz,
                                 signal.size(), rate_hz));
  test.start = static_cast<std::size_t>(first);
  for (std::size_t i = 0; i < test.signal.rate.size(); ++i) signal[test.start + i] += test.signal.rate[i];
  return test;
}

// A replayed record within the run cap (a synthesized one is capped by the scenario loader).
void check_run_length(const Scenario& sc, const SourceRecord& src) {
  if (src.measured.size() > rig::kMaxRunSamples)
    throw PhaseError(Phase::source,
                     fmt::format("{} samples to stream: more than the limit of {} samples per run (set [source] samples "
                                 "and offset to a part of the record)",
                                 src.measured.size(), rig::kMaxRunSamples));
  (void)sc;
}

// Every sample must be a value the board's single precision holds: the C3x conversion would
// saturate a larger one (1e39 -> 3.4e38) and the board would filter, and the database store, a
// record that is not the input. Refused with the sample index and value; never changed.
void check_board_range(const SourceRecord& src) {
  std::size_t outside = 0, first = 0;
  for (std::size_t k = 0; k < src.measured.size(); ++k) {
    unsigned flags = 0;
    (void)c3x_from_double_flags(src.measured[k], &flags);
    if (flags & C3X_FLAG_V) {
      if (outside++ == 0) first = k;
    }
  }
  if (outside == 0) return;
  throw PhaseError(Phase::source,
                   fmt::format("sample {} is {} {}: outside the range of the board's C3x single precision (about "
                               "-3.40282367e38 to 3.40282347e38), where it would be saturated, not filtered as given; "
                               "{} sample(s) outside in all",
                               first, src.measured[first], src.unit, outside));
}

// [board] full_scale: the front end's range. A scenario whose record leaves it asks the board for
// something no board of that kind measures: refused, as the C3x range is.
void check_full_scale(const Scenario& sc, const SourceRecord& src) {
  if (!sc.board.full_scale) return;
  const double fs = *sc.board.full_scale;
  std::size_t outside = 0, first = 0;
  for (std::size_t k = 0; k < src.measured.size(); ++k)
    if (std::abs(src.measured[k]) > fs && outside++ == 0) first = k;
  if (outside == 0) return;
  throw PhaseError(Phase::source, fmt::format("sample {} is {} {}: beyond the board's full scale ([board] full_scale = "
                                              "+-{:g} {}); {} sample(s) beyond it in all",
                                              first, src.measured[first], src.unit, fs, src.unit, outside));
}

}  // namespace

double Truth::at(std::size_t k, double rate_hz, double signal) const {
  const double t = static_cast<double>(k) / rate_hz;
  return bias + trend * t + trend2 * t * t + signal;
}

SourceRecord source_phase(const Scenario& sc) {
  SourceRecord src;
  src.unit = sc.source.unit;
  const SourceSpec& s = sc.source;
  std::vector<double> drift;
  if (s.kind == SourceSpec::Kind::Synth) {
    an::SynthSpec spec;
    if (s.model == "paper") {
      spec = an::paper_synth_spec(s.rate_hz);
    } else {
      an::DriftModel m = an::read_model_file(s.model);
      spec.ar = m.ar;
      spec.ma = m.ma;
      spec.sigma2 = m.sigma2;
    }
    spec.rate_hz = s.rate_hz;
    spec.bias = s.bias;
    spec.trend_per_s = s.trend;
    spec.trend2_per_s2 = s.trend2;
    spec.noise_sigma = s.noise;
    drift = an::synthesize(spec, s.samples, s.seed);
    src.rate_hz = s.rate_hz;
    Truth truth{s.bias, s.trend, s.trend2, {}};
    truth.drift.resize(drift.size());
    for (std::size_t k = 0; k < drift.size(); ++k) truth.drift[k] = drift[k] - truth.at(k, s.rate_hz, 0.0);
    src.truth = std::move(truth);
  } else {
    an::ReadOptions ro;
    ro.format = an::parse_record_format(s.format, "source.format");  // csv, f32 or f64: checked when loaded
    if (!s.column.empty()) ro.column = s.column;
    if (s.rate_hz > 0) ro.rate_hz = s.rate_hz;
    ro.min_samples = s.offset + 1000;
    an::Record rec = an::read_record(s.file.string(), ro);
    std::size_t end = rec.values.size();
    if (s.samples > 0) end = std::min(end, s.offset + s.samples);
    drift.assign(rec.values.begin() + static_cast<std::ptrdiff_t>(s.offset),
                 rec.values.begin() + static_cast<std::ptrdiff_t>(end));
    src.rate_hz = rec.rate_hz;
  }
  src.signal.assign(drift.size(), 0.0);
  for (const auto& sig : sc.signals)
    for (std::size_t k = 0; k < src.signal.size(); ++k)
      src.signal[k] += signal_at(sig, static_cast<double>(k) / src.rate_hz);
  if (sc.dynamics) src.dynamics = place_dynamics(sc, src.rate_hz, src.signal);
  src.measured = std::move(drift);
  for (std::size_t k = 0; k < src.measured.size(); ++k) src.measured[k] += src.signal[k];
  check_run_length(sc, src);
  check_board_range(src);
  check_full_scale(sc, src);
  return src;
}

void release_after_source(const Scenario& sc, SourceRecord& src) {
  if (src.truth) std::vector<double>().swap(src.truth->drift);  // for tests and diagnostics; no phase reads it
  if (sc.signals.empty() && !sc.dynamics) std::vector<double>().swap(src.signal);  // all zeros
}

void release_after_plan(SourceRecord& src) {
  std::vector<double>().swap(src.measured);  // the plan's input words are the input from here on
}

}  // namespace rig::core
