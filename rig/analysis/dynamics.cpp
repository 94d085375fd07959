#include "rig/analysis/dynamics.hpp"

#include <algorithm>
#include <cmath>
#include <complex>
#include <cstdio>
#include <limits>
#include <numbers>
#include <stdexcept>
#include <string>

#include <Eigen/Dense>

namespace rig::analysis {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

std::string num(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.9g", v);
  return buf;
}

[[noreturn]] void bad_plan(const std::string& field, double value, const std::string& expected) {
  throw std::invalid_argument("DynamicsPlan." + field + " = " + num(value) + ": " + expected);
}

void require_positive(const std::string& field, double v) {
  if (!(v > 0.0) || !std::isfinite(v)) bad_plan(field, v, "must be finite and > 0");
}

std::size_t samples_of(double seconds, double rate_hz) {
  return static_cast<std::size_t>(std::llround(seconds * rate_hz));
}

void require_window(std::span<const double> x, const Segment& s, const char* who) {
  if (!(s.begin <= s.measure_begin && s.measure_begin < s.end && s.end <= x.size()))
    throw std::invalid_argument(std::string(who) + ": segment [" + std::to_string(s.begin) + ", " +
                                std::to_string(s.measure_begin) + ", " + std::to_string(s.end) +
                                ") does not fit a record of " + std::to_string(x.size()) + " samples");
}

double window_mean(std::span<const double> x, std::size_t from, std::size_t to) {
  long double s = 0;
  for (std::size_t k = from; k < to; ++k) s += x[k];
  return static_cast<double>(s / static_cast<long double>(to - from));
}

// Complex amplitude C = b - j a of the least-squares fit c + a sin(w n) + b cos(w n), n = k - origin.
std::complex<double> sine_amplitude(std::span<const double> x, std::size_t from, std::size_t to, std::size_t origin,
                                    double w) {
  const auto rows = static_cast<Eigen::Index>(to - from);
  Eigen::MatrixXd a(rows, 3);
  Eigen::VectorXd y(rows);
  for (std::size_t k = from; k < to; ++k) {
    const auto r = static_cast<Eigen::Index>(k - from);
    const double phase = w * static_cast<double>(k - origin);
    a(r, 0) = std::sin(phase);
    a(r, 1) = std::cos(phase);
    a(r, 2) = 1.0;
    y(r) = x[k];
  }
  const Eigen::Vector3d p = a.colPivHouseholderQr().solve(y);
  return {p(1), -p(0)};
}

}  // namespace

TestSignal make_test_signal(const DynamicsPlan& plan) {
  require_positive("rate_hz", plan.rate_hz);
  require_positive("lead_in_s", plan.lead_in_s);
  require_positive("constant_s", plan.constant_s);
  if (!(plan.step_s >= 0.0) || !std::isfinite(plan.step_s)) bad_plan("step_s", plan.step_s, "must be finite and >= 0 (0: no step)");
  if (!(plan.constant_settle_s >= 0.0)) bad_plan("constant_settle_s", plan.constant_settle_s, "must be >= 0");
  if (!(plan.constant_settle_s < plan.constant_s))
    bad_plan("constant_settle_s", plan.constant_settle_s, "must be shorter than constant_s = " + num(plan.constant_s));
  if (plan.step_s > 0.0 && !(plan.constant_settle_s < plan.step_s))
    bad_plan("constant_settle_s", plan.constant_settle_s, "must be shorter than step_s = " + num(plan.step_s));
  if (!(plan.constant_rate != 0.0) || !std::isfinite(plan.constant_rate))
    bad_plan("constant_rate", plan.constant_rate, "must be finite and non-zero (the DC gain divides by it)");
  if (plan.step_s > 0.0 && (!(plan.step_rate != plan.constant_rate) || !std::isfinite(plan.step_rate)))
    bad_plan("step_rate", plan.step_rate, "must be finite and differ from constant_rate = " + num(plan.constant_rate));
  if (!plan.sine_hz.empty()) {
    require_positive("sine_amplitude", plan.sine_amplitude);
    require_positive("sine_periods", plan.sine_periods);
    if (!(plan.sine_settle_s >= 0.0) || !std::isfinite(plan.sine_settle_s))
      bad_plan("sine_settle_s", plan.sine_settle_s, "must be finite and >= 0");
    if (!(plan.sine_measure_s >= 0.0) || !std::isfinite(plan.sine_measure_s))
      bad_plan("sine_measure_s", plan.sine_measure_s, "must be finite and >= 0");
  }
  const double nyquist = 0.5 * plan.rate_hz;
  for (std::size_t i = 0; i < plan.sine_hz.size(); ++i)
    if (!(plan.sine_hz[i] > 0.0 && plan.sine_hz[i] < nyquist))
      bad_plan("sine_hz[" + std::to_string(i) + "]", plan.sine_hz[i],
               "must be in (0, " + num(nyquist) + ") Hz (Nyquist of rate_hz)");

  TestSignal sig;
  sig.rate_hz = plan.rate_hz;
  auto add_level = [&](Segment::Kind kind, double level, double duration_s, double settle_s) {
    Segment s;
    s.kind = kind;
    s.level = level;
    s.begin = sig.rate.size();
    s.end = s.begin + std::max<std::size_t>(1, samples_of(duration_s, plan.rate_hz));
    s.measure_begin = std::min(s.end - 1, s.begin + samples_of(settle_s, plan.rate_hz));
    sig.rate.resize(s.end, level);
    sig.segments.push_back(s);
  };
  // The lead-in is measured over its second half (the zero level before the first step).
  add_level(Segment::Kind::lead_in, 0.0, plan.lead_in_s, 0.5 * plan.lead_in_s);
  add_level(Segment::Kind::constant, plan.constant_rate, plan.constant_s, plan.constant_settle_s);
  if (plan.step_s > 0.0) add_level(Segment::Kind::step, plan.step_rate, plan.step_s, plan.constant_settle_s);
  for (double f : plan.sine_hz) {
    Segment s;
    s.kind = Segment::Kind::sine;
    s.amplitude = plan.sine_amplitude;
    s.frequency_hz = f;
    s.begin = sig.rate.size();
    s.measure_begin = s.begin + samples_of(plan.sine_settle_s, plan.rate_hz);
    const double periods = std::ceil(std::max(plan.sine_periods, plan.sine_measure_s * f) - 1e-9);
    s.end = s.measure_begin + std::max<std::size_t>(1, static_cast<std::size_t>(std::llround(periods * plan.rate_hz / f)));
    const double w = 2.0 * std::numbers::pi * f / plan.rate_hz;
    sig.rate.resize(s.end);
    for (std::size_t k = s.begin; k < s.end; ++k) sig.rate[k] = s.amplitude * std::sin(w * static_cast<double>(k - s.begin));
    sig.segments.push_back(s);
  }
  return sig;
}

std::vector<double> signal_response(std::span<const double> output, std::span<const double> baseline) {
  if (!baseline.empty() && baseline.size() != output.size())
    throw std::invalid_argument("signal_response: baseline has " + std::to_string(baseline.size()) +
                                " samples, output " + std::to_string(output.size()));
  std::vector<double> r(output.begin(), output.end());
  if (!baseline.empty())
    for (std::size_t k = 0; k < r.size(); ++k) r[k] -= baseline[k];
  return r;
}

double measure_dc_gain(std::span<const double> response, const Segment& level) {
  require_window(response, level, "measure_dc_gain");
  if (!(level.level != 0.0)) throw std::invalid_argument("measure_dc_gain: the segment's level is 0");
  return window_mean(response, level.measure_begin, level.end) / level.level;
}

StepMeasurement measure_step(std::span<const double> response, const Segment& before, const Segment& step,
                             double rate_hz) {
  require_window(response, before, "measure_step (before)");
  require_window(response, step, "measure_step (step)");
  if (!(rate_hz > 0.0)) throw std::invalid_argument("measure_step: rate must be > 0");
  if (step.begin == 0 || before.end > step.begin)
    throw std::invalid_argument("measure_step: the level before must end at or before the step");
  StepMeasurement m;
  m.initial = window_mean(response, before.measure_begin, before.end);
  m.final = window_mean(response, step.measure_begin, step.end);
  const double d = m.final - m.initial;
  if (!(d != 0.0) || !std::isfinite(d)) {
    m.rise_time_s = m.settling_time_s = m.overshoot = m.group_delay_s = kNaN;
    return m;
  }
  const double ts = 1.0 / rate_hz;
  auto v = [&](std::size_t k) { return (response[k] - m.initial) / d; };
  // Sample k sits at t = (k - step.begin) T_s; the first index looked at is step.begin - 1.
  const std::size_t k0 = step.begin;
  auto t_of = [&](std::size_t k) { return static_cast<double>(k) - static_cast<double>(k0); };
  double t10 = kNaN, t90 = kNaN, vmax = -INFINITY;
  std::size_t last_out = k0 - 1;
  bool out_at_start = std::abs(v(k0 - 1) - 1.0) > 0.02;
  bool any_out = out_at_start;
  long double delay = 0;
  for (std::size_t k = k0; k < step.end; ++k) {
    const double vk = v(k), vp = v(k - 1);
    if (std::isnan(t10) && vk >= 0.1 && vp < 0.1) t10 = t_of(k - 1) + (0.1 - vp) / (vk - vp);
    if (std::isnan(t90) && vk >= 0.9 && vp < 0.9) t90 = t_of(k - 1) + (0.9 - vp) / (vk - vp);
    vmax = std::max(vmax, vk);
    if (std::abs(vk - 1.0) > 0.02) {
      last_out = k;
      any_out = true;
    }
    delay += 1.0 - vk;
  }
  m.rise_time_s = (t90 - t10) * ts;
  if (!any_out) {
    m.settling_time_s = 0.0;  // in band from before the step: no step to speak of
  } else if (last_out + 1 >= step.end) {
    m.settling_time_s = kNaN;  // still outside the band at the segment's end
  } else {
    const double vo = v(last_out), vi = v(last_out + 1);
    const double edge = vo > 1.0 ? 1.02 : 0.98;
    m.settling_time_s = std::max(0.0, t_of(last_out) + (edge - vo) / (vi - vo)) * ts;
  }
  m.overshoot = std::max(0.0, vmax - 1.0);
  m.group_delay_s = static_cast<double>(delay) * ts;
  return m;
}

SineMeasurement measure_sine(std::span<const double> response, std::span<const double> input, const Segment& sine,
                             double rate_hz) {
  require_window(response, sine, "measure_sine");
  if (input.size() != response.size())
    throw std::invalid_argument("measure_sine: input has " + std::to_string(input.size()) + " samples, response " +
                                std::to_string(response.size()));
  if (!(rate_hz > 0.0) || !(sine.frequency_hz > 0.0 && sine.frequency_hz < 0.5 * rate_hz))
    throw std::invalid_argument("measure_sine: frequency " + num(sine.frequency_hz) + " Hz not in (0, Nyquist of " +
                                num(rate_hz) + " Hz)");
  const double samples_per_period = rate_hz / sine.frequency_hz;
  const std::size_t avail = sine.end - sine.measure_begin;
  const auto periods = static_cast<std::size_t>(std::floor(static_cast<double>(avail) / samples_per_period + 1e-9));
  if (periods < 1)
    throw std::invalid_argument("measure_sine: the window of " + std::to_string(avail) + " samples holds less than one period at " +
                                num(sine.frequency_hz) + " Hz");
  const std::size_t n = std::min(avail, static_cast<std::size_t>(std::llround(static_cast<double>(periods) * samples_per_period)));
  const std::size_t from = sine.end - n;
  const double w = 2.0 * std::numbers::pi * sine.frequency_hz / rate_hz;
  const std::complex<double> c_in = sine_amplitude(input, from, sine.end, sine.begin, w);
  const std::complex<double> c_out = sine_amplitude(response, from, sine.end, sine.begin, w);
  if (c_in == 0.0) throw std::invalid_argument("measure_sine: no sine in the input at " + num(sine.frequency_hz) + " Hz");
  const std::complex<double> h = c_out / c_in;
  SineMeasurement m;
  m.frequency_hz = sine.frequency_hz;
  m.gain = std::abs(h);
  m.phase_rad = std::arg(h);
  m.samples = n;
  m.periods = periods;
  return m;
}

BandwidthEstimate bandwidth_from_gains(std::span<const double> frequency_hz, std::span<const double> gain,
                                       double dc_gain) {
  if (frequency_hz.size() != gain.size() || frequency_hz.empty())
    throw std::invalid_argument("bandwidth_from_gains: need as many gains as frequencies, at least one (got " +
                                std::to_string(frequency_hz.size()) + " and " + std::to_string(gain.size()) + ")");
  for (std::size_t i = 0; i < frequency_hz.size(); ++i) {
    if (!(frequency_hz[i] > 0.0) || (i > 0 && !(frequency_hz[i] > frequency_hz[i - 1])))
      throw std::invalid_argument("bandwidth_from_gains: frequencies must be > 0 and ascending (at index " +
                                  std::to_string(i) + ": " + num(frequency_hz[i]) + " Hz)");
    if (!(gain[i] >= 0.0)) throw std::invalid_argument("bandwidth_from_gains: gain " + num(gain[i]) + " at index " + std::to_string(i));
  }
  const double level = std::abs(dc_gain) / std::sqrt(2.0);
  std::size_t i = 0;
  while (i < gain.size() && gain[i] > level) ++i;
  if (i == gain.size()) return {frequency_hz.back(), BandwidthEstimate::Bracket::above_grid};
  if (i == 0) return {frequency_hz.front(), BandwidthEstimate::Bracket::below_grid};
  // Linear in (ln f, dB); a zero gain is -inf dB: the crossing is then at the grid point before.
  const double x0 = std::log(frequency_hz[i - 1]), x1 = std::log(frequency_hz[i]);
  const double g0 = 20.0 * std::log10(gain[i - 1]), g1 = 20.0 * std::log10(gain[i]);
  const double gl = 20.0 * std::log10(level);
  const double frac = std::isfinite(g1) ? (gl - g0) / (g1 - g0) : 0.0;
  return {std::exp(x0 + frac * (x1 - x0)), BandwidthEstimate::Bracket::within};
}

double bandwidth_interpolation_accuracy(double grid_ratio, double kappa) {
  if (!(grid_ratio > 1.0) || !(kappa >= 0.0))
    throw std::invalid_argument("bandwidth_interpolation_accuracy: need grid ratio > 1 and kappa >= 0");
  const double h = std::log(grid_ratio);
  return std::expm1(kappa * h * h / 8.0);
}

DynamicsMeasurement measure_dynamics(std::span<const double> output, std::span<const double> baseline,
                                     const TestSignal& signal) {
  if (output.size() != signal.rate.size())
    throw std::invalid_argument("measure_dynamics: output has " + std::to_string(output.size()) +
                                " samples, the test signal " + std::to_string(signal.rate.size()));
  const std::vector<double> r = signal_response(output, baseline);
  DynamicsMeasurement m;
  m.dc_gain = kNaN;
  m.step = {kNaN, kNaN, kNaN, kNaN, kNaN, kNaN};
  m.bandwidth = {kNaN, BandwidthEstimate::Bracket::above_grid};
  std::vector<double> f, g;
  for (std::size_t i = 0; i < signal.segments.size(); ++i) {
    const Segment& s = signal.segments[i];
    switch (s.kind) {
      case Segment::Kind::constant: m.dc_gain = measure_dc_gain(r, s); break;
      case Segment::Kind::step:
        if (i == 0) throw std::invalid_argument("measure_dynamics: a step segment needs a level before it");
        m.step = measure_step(r, signal.segments[i - 1], s, signal.rate_hz);
        break;
      case Segment::Kind::sine:
        m.sines.push_back(measure_sine(r, signal.rate, s, signal.rate_hz));
        break;
      case Segment::Kind::lead_in: break;
    }
  }
  if (!m.sines.empty()) {
    std::vector<SineMeasurement> sorted = m.sines;
    std::sort(sorted.begin(), sorted.end(), [](const auto& a, const auto& b) { return a.frequency_hz < b.frequency_hz; });
    for (const auto& s : sorted) {
      f.push_back(s.frequency_hz);
      g.push_back(s.gain);
    }
    m.bandwidth = bandwidth_from_gains(f, g, m.dc_gain);
  }
  return m;
}

}  // namespace rig::analysis
