#include "kf_host.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

#include <Eigen/Eigenvalues>

#include "c3x_float.h"

namespace dsp::filter {

namespace {

std::string fmt_double(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

unsigned state_dim(Form form, std::size_t p, std::size_t q) {
  return form == Form::paper ? static_cast<unsigned>(p) : static_cast<unsigned>(std::max(p, q + 1));
}

}  // namespace

std::string status_name(int kf_status) {
  switch (kf_status) {
    case KF_OK: return "ok";
    case KF_E_NULL: return "null state or config";
    case KF_E_FORM: return "unknown form";
    case KF_E_ORDER: return "orders out of range (p <= 4, q <= 3, state dimension 1..4)";
    case KF_E_R: return "R must be > 0";
    case KF_E_Q: return "sigma_a^2 must be >= 0";
    case KF_E_P0: return "p0 must be > 0";
    case KF_E_DT: return "dt must be >= 0";
    case KF_E_VALUE: return "coefficient not representable in this arithmetic";
    default: return "unknown status " + std::to_string(kf_status);
  }
}

void state_space(Form form, std::span<const double> phi, std::span<const double> theta, double sigma2,
                 StateMatrix& transition, StateMatrix& process_noise) {
  const unsigned n = state_dim(form, phi.size(), theta.size());
  transition = StateMatrix::Zero(n, n);
  StateVector g = StateVector::Zero(n);
  g(0) = 1.0;
  if (form == Form::paper) {
    for (std::size_t i = 0; i < phi.size(); ++i) transition(0, static_cast<Eigen::Index>(i)) = phi[i];
    for (unsigned i = 1; i < n; ++i) transition(i, i - 1) = 1.0;
  } else {
    for (std::size_t i = 0; i < phi.size(); ++i) transition(static_cast<Eigen::Index>(i), 0) = phi[i];
    for (unsigned i = 0; i + 1 < n; ++i) transition(i, i + 1) = 1.0;
    for (std::size_t j = 0; j < theta.size(); ++j) g(static_cast<Eigen::Index>(j + 1)) = theta[j];
  }
  process_noise = sigma2 * g * g.transpose();
}

FilterDesign design_filter(const ModelCoefficients& model, const DesignOptions& options) {
  const std::size_t p = model.phi.size();
  const std::size_t q = model.form == Form::paper ? 0 : model.theta.size();
  if (model.form != Form::paper && model.form != Form::arma && model.form != Form::steady)
    throw DesignError("design_filter: unknown form");
  if (p > KF_MAX_P || model.theta.size() > KF_MAX_Q)
    throw DesignError("design_filter: orders p=" + std::to_string(p) + " q=" +
                      std::to_string(model.theta.size()) + " exceed p <= 4, q <= 3");
  const unsigned n = state_dim(model.form, p, q);
  if (n == 0 || n > KF_MAX_STATE)
    throw DesignError("design_filter: state dimension " + std::to_string(n) + " not in 1..4");
  if (!(model.r > 0.0) || !std::isfinite(model.r))
    throw DesignError("design_filter: R = " + fmt_double(model.r) + " must be finite and > 0");
  if (!(model.sigma2 >= 0.0) || !std::isfinite(model.sigma2))
    throw DesignError("design_filter: sigma2 = " + fmt_double(model.sigma2) + " must be finite and >= 0");
  if (!(model.p0 > 0.0) || !std::isfinite(model.p0))
    throw DesignError("design_filter: p0 = " + fmt_double(model.p0) + " must be finite and > 0");
  if (!(model.dt_s >= 0.0) || !std::isfinite(model.dt_s))
    throw DesignError("design_filter: dt = " + fmt_double(model.dt_s) + " s must be finite and >= 0");

  FilterDesign d;
  kf_config& c = d.config;
  c = kf_config{};
  c.form = static_cast<unsigned>(model.form);
  c.p = static_cast<unsigned>(p);
  c.q = static_cast<unsigned>(model.theta.size());
  for (auto& w : c.phi_word) w = C3X_WORD_ZERO;
  for (auto& w : c.theta_word) w = C3X_WORD_ZERO;
  for (auto& w : c.gain_word) w = C3X_WORD_ZERO;
  std::vector<double> phi_q(p), theta_q(q);
  for (std::size_t i = 0; i < p; ++i) {
    c.phi_word[i] = c3x_from_double(model.phi[i]);
    phi_q[i] = c3x_to_double(c.phi_word[i]);
  }
  for (std::size_t j = 0; j < model.theta.size(); ++j) c.theta_word[j] = c3x_from_double(model.theta[j]);
  for (std::size_t j = 0; j < q; ++j) theta_q[j] = c3x_to_double(c.theta_word[j]);
  c.q_word = c3x_from_double(model.sigma2);
  c.r_word = c3x_from_double(model.r);
  c.p0_word = c3x_from_double(model.p0);
  c.bias_word = c3x_from_double(model.bias);
  c.trend1_word = c3x_from_double(model.trend1_per_s);
  c.trend2_word = c3x_from_double(model.trend2_per_s2);
  c.dt_word = c3x_from_double(model.dt_s);

  // Riccati on the quantised model (what the board holds), predicted covariance form.
  d.n = n;
  state_space(model.form, phi_q, theta_q, c3x_to_double(c.q_word), d.transition, d.process_noise);
  const StateMatrix& t = d.transition;
  const double r = c3x_to_double(c.r_word);
  StateMatrix pp = c3x_to_double(c.p0_word) * t * t.transpose() + d.process_noise;
  StateVector k(n);
  bool converged = false;
  int it = 0;
  for (it = 1; it <= options.max_iterations; ++it) {
    const double s = pp(0, 0) + r;
    k = pp.col(0) / s;
    StateMatrix upd = pp - k * pp.row(0);
    StateMatrix next = t * upd * t.transpose() + d.process_noise;
    next = 0.5 * (next + next.transpose()).eval();
    const double change = (next - pp).cwiseAbs().maxCoeff();
    const double scale = next.cwiseAbs().maxCoeff();
    pp = next;
    if (!std::isfinite(scale)) break;
    if (change <= options.relative_tolerance * scale) {
      converged = true;
      break;
    }
  }
  if (!converged)
    throw DesignError("design_filter: Riccati iteration did not converge in " +
                      std::to_string(options.max_iterations) + " iterations (unobservable or unstable model?)");
  d.riccati_iterations = it;
  d.p_pred = pp;
  d.gain = pp.col(0) / (pp(0, 0) + r);
  // The steady filter must be stable: spectral radius of (I - K Z) T below 1.
  StateMatrix z_row = StateMatrix::Zero(n, n);
  z_row(0, 0) = 1.0;
  StateMatrix closed = (StateMatrix::Identity(n, n) - d.gain * z_row.row(0)) * t;
  Eigen::EigenSolver<Eigen::MatrixXd> es(Eigen::MatrixXd(closed), false);
  const double radius = es.eigenvalues().cwiseAbs().maxCoeff();
  if (!(radius < 1.0))
    throw DesignError("design_filter: closed-loop spectral radius " + fmt_double(radius) + " >= 1");
  for (unsigned i = 0; i < n; ++i) c.gain_word[i] = c3x_from_double(d.gain(i));
  return d;
}

ReferenceFilter::ReferenceFilter(const kf_config& config) {
  const int st = kf_dbl_configure(&state_, &config);
  if (st != KF_OK) throw DesignError("ReferenceFilter: configure rejected: " + status_name(st));
}

double ReferenceFilter::in_value(std::uint32_t word) { return c3x_to_double(word); }

std::vector<double> ReferenceFilter::run(std::span<const std::uint32_t> in_words) {
  std::vector<double> out(in_words.size());
  run(in_words, out);
  return out;
}

// = step() per word (kf_dbl_run_words_values: step_value of the word's exact value), in blocks
// that fit its 32-bit count.
void ReferenceFilter::run(std::span<const std::uint32_t> in_words, std::span<double> out) {
  if (out.size() != in_words.size())
    throw std::invalid_argument("ReferenceFilter::run: " + std::to_string(in_words.size()) + " input words but room for " +
                                std::to_string(out.size()) + " outputs");
  constexpr std::size_t kBlock = std::size_t{1} << 30;
  for (std::size_t i = 0; i < in_words.size(); i += kBlock) {
    const auto n = static_cast<dsp_u32>(std::min(kBlock, in_words.size() - i));
    kf_dbl_run_words_values(&state_, in_words.data() + i, out.data() + i, n);
  }
}

kf_snapshot ReferenceFilter::snapshot() const {
  kf_snapshot s{};
  kf_dbl_snapshot(&state_, &s);
  return s;
}

ModelledFilter::ModelledFilter(const kf_config& config, Arithmetic arithmetic) : arithmetic_(arithmetic) {
  const int st = arithmetic == Arithmetic::c3x ? kf_c3x_configure(&c3x_, &config) : kf_f32_configure(&f32_, &config);
  if (st != KF_OK) throw DesignError("ModelledFilter: configure rejected: " + status_name(st));
}

void ModelledFilter::reset() {
  if (arithmetic_ == Arithmetic::c3x)
    kf_c3x_reset(&c3x_);
  else
    kf_f32_reset(&f32_);
  last_cycles_ = max_cycles_ = 0;
  total_cycles_ = 0;
}

std::uint32_t ModelledFilter::step(std::uint32_t in_word) {
  if (arithmetic_ != Arithmetic::c3x) return kf_f32_step(&f32_, in_word);
  const std::uint32_t out = kf_c3x_step(&c3x_, in_word);
  last_cycles_ = kf_c3x_cycles(&c3x_);
  max_cycles_ = std::max(max_cycles_, last_cycles_);
  total_cycles_ += last_cycles_;
  return out;
}

// = step() per word. kf_<v>_run does the work; the transient (while the gain is not yet fixed)
// goes step by step so that max_cycles sees each step, after that every step costs the same
// cycles (kf_core.h), so the last one is also the largest of a block. Blocks of 2^16 samples
// keep kf_c3x_run's 32-bit cycle sum from wrapping (a step costs well under 2^16 cycles).
std::vector<std::uint32_t> ModelledFilter::run(std::span<const std::uint32_t> in_words) {
  std::vector<std::uint32_t> out(in_words.size());
  constexpr std::size_t kBlock = std::size_t{1} << 16;
  std::size_t i = 0;
  if (arithmetic_ == Arithmetic::c3x) {
    for (; i < in_words.size() && !kf_c3x_fixed_gain(&c3x_); ++i) out[i] = step(in_words[i]);
  }
  for (; i < in_words.size(); i += kBlock) {
    const auto n = static_cast<dsp_u32>(std::min(kBlock, in_words.size() - i));
    if (arithmetic_ != Arithmetic::c3x) {
      kf_f32_run(&f32_, in_words.data() + i, out.data() + i, n);
      continue;
    }
    total_cycles_ += kf_c3x_run(&c3x_, in_words.data() + i, out.data() + i, n);
    last_cycles_ = kf_c3x_cycles(&c3x_);
    max_cycles_ = std::max(max_cycles_, last_cycles_);
  }
  return out;
}

std::uint32_t ModelledFilter::faults() const {
  return arithmetic_ == Arithmetic::c3x ? kf_c3x_faults(&c3x_) : kf_f32_faults(&f32_);
}

kf_snapshot ModelledFilter::snapshot() const {
  kf_snapshot s{};
  if (arithmetic_ == Arithmetic::c3x)
    kf_c3x_snapshot(&c3x_, &s);
  else
    kf_f32_snapshot(&f32_, &s);
  return s;
}

}  // namespace dsp::filter
