// Dynamic fidelity measured on a board's output: a test rate signal (constant rate, a step, a
// stepped sine) and the kernels that measure DC gain, step-response figures, group delay, gain and
// phase at the stated frequencies and the -3 dB bandwidth from what the board sent back. Pure
// functions over spans; no I/O. The expectation they are compared with is the configured filter's
// closed form (dsp-bridge/filter/kf_response.hpp). Methods, conventions and accuracy:
// docs/filter.md, "Dynamic response".
#pragma once

#include <cstddef>
#include <span>
#include <vector>

namespace rig::analysis {

// A dynamic test in physical units: rates in the signal's unit (deg/s for a gyro), times in s,
// frequencies in Hz. Durations are rounded to whole samples. The signal is, in order:
//   lead-in    0 for lead_in_s: the filter's covariance recursion converges (take at least the
//              design's riccati_iterations samples) and the zero level is seen;
//   constant   constant_rate for constant_s (the DC gain);
//   step       step_rate for step_s: the step constant_rate -> step_rate (omitted if step_s = 0);
//   sines      one burst per frequency of sine_hz, sine_amplitude sin(2 pi f (t - t_burst)),
//              sine_settle_s of transient allowance, then whole periods measured: the smallest
//              whole number >= max(sine_periods, sine_measure_s f).
// constant_settle_s (constant and step segments) is the part of a level not averaged: the
// filter's step transient. Choose the allowances so the transient has decayed far below the
// accuracy wanted (kf_response's transient_samples gives it for a design).
struct DynamicsPlan {
  double rate_hz = 100.0;
  double lead_in_s = 20.0;
  double constant_rate = 50.0;
  double constant_s = 20.0;
  double step_rate = 100.0;
  double step_s = 20.0;
  double constant_settle_s = 5.0;
  double sine_amplitude = 10.0;
  std::vector<double> sine_hz;  // each in (0, rate_hz / 2)
  double sine_settle_s = 5.0;
  double sine_periods = 4.0;     // at least this many whole periods measured per burst
  double sine_measure_s = 10.0;  // and at least this long
};

struct Segment {
  enum class Kind { lead_in, constant, step, sine };
  Kind kind = Kind::lead_in;
  std::size_t begin = 0;          // first sample of the segment
  std::size_t measure_begin = 0;  // first sample measured (after the transient allowance)
  std::size_t end = 0;            // one past the last
  double level = 0.0;             // lead_in / constant / step: the rate held
  double amplitude = 0.0;         // sine
  double frequency_hz = 0.0;      // sine
};

struct TestSignal {
  double rate_hz = 0.0;
  std::vector<double> rate;       // the input rate, one value per sample (sample k at t = k / rate_hz)
  std::vector<Segment> segments;  // in time order, contiguous, covering the whole signal
};

// Throws std::invalid_argument naming the field for a bad plan (non-positive rate or duration,
// an allowance not shorter than its segment, a zero constant rate or step, a frequency outside
// (0, Nyquist), a non-positive amplitude).
TestSignal make_test_signal(const DynamicsPlan& plan);

// output - baseline, sample by sample (baseline: what the board outputs without the signal, the
// bias and trend its filter was configured with; empty = zero). Throws on a length mismatch.
std::vector<double> signal_response(std::span<const double> output, std::span<const double> baseline);

// Mean response over [measure_begin, end) of a level segment divided by its level.
double measure_dc_gain(std::span<const double> response, const Segment& level);

// Step-response figures of the step into `step` from the level of `before` (the preceding
// segment). The response is normalised v = (r - r_before) / (r_after - r_before), r_before and
// r_after its means over the two segments' measured windows, and read with the closed form's
// convention (kf_response.hpp StepFigures): step at sample step.begin (t = 0), sample
// step.begin - 1 at t = -T_s, linear between samples. group_delay_s = T_s sum_{j >= 0} (1 - v(j))
// over the step segment: the first moment of the impulse response over its zeroth, i.e. the
// low-frequency group delay (the sum over the measured window is zero by construction of
// r_after). NaN where undefined: no step (r_after = r_before), a level never crossed, or a
// response still outside +-2 % at the segment's last sample (settling).
struct StepMeasurement {
  double initial = 0.0;          // r_before
  double final = 0.0;            // r_after
  double rise_time_s = 0.0;      // 10 % -> 90 %
  double settling_time_s = 0.0;  // into +-2 % for good (>= 0)
  double overshoot = 0.0;        // max(0, max v - 1)
  double group_delay_s = 0.0;
};
StepMeasurement measure_step(std::span<const double> response, const Segment& before, const Segment& step,
                             double rate_hz);

// Gain and phase at a burst's frequency: least-squares fit of c + a sin(w n) + b cos(w n),
// n = k - begin, to the response and to the input over the last whole periods of the burst's
// measured window (the whole periods that fit, rounded to samples); H = C_response / C_input with
// C = b - j a. Over whole periods the fit moves C by at most 2 rms(e) for an additive error e, so
// |H_measured - H| <= 2 rms(e) / amplitude. Throws std::invalid_argument when the window holds
// less than one period.
struct SineMeasurement {
  double frequency_hz = 0.0;
  double gain = 0.0;
  double phase_rad = 0.0;  // arg H in (-pi, pi]; negative = lag
  std::size_t samples = 0;
  std::size_t periods = 0;
};
SineMeasurement measure_sine(std::span<const double> response, std::span<const double> input, const Segment& sine,
                             double rate_hz);

// -3 dB bandwidth from stepped-sine gains (frequencies ascending): the first grid frequency whose
// gain is <= |dc_gain| / sqrt(2), interpolated linearly in (ln f, dB) with the grid point before
// it. `bracket` says what the value is when the level is not crossed inside the grid.
struct BandwidthEstimate {
  enum class Bracket { within, below_grid, above_grid };
  double hz = 0.0;  // within: the interpolated crossing; below_grid: f_0 (an upper bound);
                    // above_grid: f_last (a lower bound)
  Bracket bracket = Bracket::within;
};
BandwidthEstimate bandwidth_from_gains(std::span<const double> frequency_hz, std::span<const double> gain,
                                       double dc_gain);

// Accuracy of that interpolation on a grid with ratio rho between neighbours: with g(x) the gain
// in dB against x = ln f, linear interpolation errs by at most h^2 / 8 max|g''| (h = ln rho), which
// moves the crossing by at most that over |g'|: |ln(f_est / f_true)| <= kappa h^2 / 8, kappa =
// max|g''| / min|g'| over the bracket (kappa = 1 for a first-order low-pass at its corner).
// Returns exp(kappa h^2 / 8) - 1, the relative bound.
double bandwidth_interpolation_accuracy(double grid_ratio, double kappa = 1.0);

// Everything at once over a TestSignal: DC gain from the constant segment, the step figures from
// the step segment (NaN if the plan had none), a SineMeasurement per burst and the bandwidth from
// their gains against that DC gain (above_grid with hz NaN when there are no bursts).
struct DynamicsMeasurement {
  double dc_gain = 0.0;
  StepMeasurement step;
  std::vector<SineMeasurement> sines;
  BandwidthEstimate bandwidth;
};
DynamicsMeasurement measure_dynamics(std::span<const double> output, std::span<const double> baseline,
                                     const TestSignal& signal);

}  // namespace rig::analysis
