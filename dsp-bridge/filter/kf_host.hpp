// Host side of the filter core: filter design (model -> kf_config of C3x words, steady-state gain
// from the discrete Riccati equation), and runners for the reference (double) and modelled
// (C3x / IEEE single) variants of kf_core. Docs: docs/filter.md.
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <stdexcept>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "kf_core.h"

namespace dsp::filter {

enum class Form : unsigned { paper = KF_FORM_PAPER, arma = KF_FORM_ARMA, steady = KF_FORM_STEADY };

// Sign convention: x(k) = sum phi_i x(k-i) + a(k) + sum theta_j a(k-j); var a = sigma2.
struct ModelCoefficients {
  Form form = Form::paper;
  std::vector<double> phi;     // p <= 4
  std::vector<double> theta;   // q <= 3 (ignored by the paper form)
  double sigma2 = 0.0;         // process noise variance sigma_a^2, units^2
  double r = 0.0;              // measurement noise variance R, units^2
  double p0 = 1.0;             // P(0) = p0 I
  double bias = 0.0;           // units
  double trend1_per_s = 0.0;   // units / s
  double trend2_per_s2 = 0.0;  // units / s^2
  double dt_s = 1.0;           // sample period
};

// Bad model, or a Riccati iteration that did not converge.
class DesignError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

using StateMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, 4, 4>;
using StateVector = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, 4, 1>;

struct FilterDesign {
  kf_config config{};          // C3x words; gain_word filled for every form
  unsigned n = 0;              // state dimension
  StateMatrix transition;      // T of the form, from the quantised coefficients
  StateMatrix process_noise;   // Q
  StateVector gain;            // steady-state K (double)
  StateMatrix p_pred;          // steady-state predicted covariance
  int riccati_iterations = 0;  // iterations to convergence
};

struct DesignOptions {
  double relative_tolerance = 1e-14;  // max |dP| <= tol * max |P|
  int max_iterations = 1'000'000;
};

// The filter's state-space matrices for a form and orders, from double coefficients.
// Companion (paper) or Harvey (arma, steady) transition; Q = sigma2 g g^T.
void state_space(Form form, std::span<const double> phi, std::span<const double> theta, double sigma2,
                 StateMatrix& transition, StateMatrix& process_noise);

// Quantises the model to C3x words and computes the steady-state gain of the quantised model by
// iterating the Riccati equation in double from P(0) = p0 I. Throws DesignError.
FilterDesign design_filter(const ModelCoefficients& model, const DesignOptions& options = {});

// The double variant (the golden reference) over C3x input words.
class ReferenceFilter {
 public:
  explicit ReferenceFilter(const kf_config& config);  // throws DesignError on a rejected config
  void reset() { kf_dbl_reset(&state_); }
  double step(std::uint32_t in_word) { return kf_dbl_step_value(&state_, in_value(in_word)); }
  std::vector<double> run(std::span<const std::uint32_t> in_words);
  // The same into a caller's buffer; out.size() must equal in_words.size() (std::invalid_argument).
  void run(std::span<const std::uint32_t> in_words, std::span<double> out);
  std::uint32_t faults() const { return kf_dbl_faults(&state_); }
  kf_snapshot snapshot() const;

 private:
  static double in_value(std::uint32_t word);
  kf_dbl_state state_{};
};

enum class Arithmetic { c3x, ieee32 };

// A modelled board variant: C3x words in, C3x words out (exactly what a board would send).
class ModelledFilter {
 public:
  explicit ModelledFilter(const kf_config& config, Arithmetic arithmetic = Arithmetic::c3x);
  void reset();
  std::uint32_t step(std::uint32_t in_word);
  std::vector<std::uint32_t> run(std::span<const std::uint32_t> in_words);
  std::uint32_t faults() const;
  kf_snapshot snapshot() const;
  // Modelled C3x cycles (c3x arithmetic only): last step, worst step and total since reset.
  std::uint32_t last_cycles() const { return last_cycles_; }
  std::uint32_t max_cycles() const { return max_cycles_; }
  std::uint64_t total_cycles() const { return total_cycles_; }
  Arithmetic arithmetic() const { return arithmetic_; }

 private:
  Arithmetic arithmetic_;
  kf_c3x_state c3x_{};
  kf_f32_state f32_{};
  std::uint32_t last_cycles_ = 0, max_cycles_ = 0;
  std::uint64_t total_cycles_ = 0;
};

// Human-readable name of a kf_<v>_configure status.
std::string status_name(int kf_status);

}  // namespace dsp::filter
