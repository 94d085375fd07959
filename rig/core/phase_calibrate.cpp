// Phase "calibrate": the held-out split. Bias, trend and the drift model (fit, or the paper's or
// a file's coefficients) come from the calibration segment alone; nothing judged is computed on
// it, so a filter that does not follow its input cannot pass mean preservation by construction.
// A fitted order that does not converge ends the run here, or, as the scenario's fit_fallback
// says, gives way to the best converged candidate (BIC or the paper's residual-variance rule).
#include <algorithm>
#include <cmath>
#include <stdexcept>

#include <fmt/format.h>

#include "rig/analysis/model_file.hpp"
#include "rig/core/judge.hpp"
#include "rig/core/phases.hpp"
#include "rig/core/scoring.hpp"
#include "rig/support/errors.hpp"

namespace rig::core {
namespace {

namespace an = rig::analysis;

// First sample index k with k / rate >= t.
std::size_t sample_at(double t_s, double rate_hz, std::size_t n) {
  const double k = std::ceil(t_s * rate_hz - 1e-9);
  if (!(k > 0)) return 0;
  return k >= static_cast<double>(n) ? n : static_cast<std::size_t>(k);  // compared as doubles: no overflowing cast
}

// The [dynamics] test signal's window: after the calibration segment, clear of every [[signals]]
// window (their sum would be measured as the filter's response to the test signal).
void add_dynamics_window(const Scenario& sc, const DynamicsTest& test, double rate_hz, Segments& seg) {
  const Window w{test.start, test.end()};
  const std::string where = fmt::format("{}:{}: dynamics", sc.file.string(), sc.dynamics ? sc.dynamics->line : 0);
  if (w.begin < seg.calibration_end)
    throw PhaseError(Phase::calibrate,
                     fmt::format("{}: the test signal starts at {:g} s, inside the calibration segment [0, {:g} s) ({}): "
                                 "the calibration must see the gyro at rest; raise start_s or shorten [calibration]",
                                 where, static_cast<double>(w.begin) / rate_hz,
                                 static_cast<double>(seg.calibration_end) / rate_hz, seg.rule));
  for (const Window& other : seg.signals)
    if (other.begin < w.end && w.begin < other.end)
      throw PhaseError(Phase::calibrate,
                       fmt::format("{}: the test signal [{:g} s, {:g} s) overlaps the [[signals]] window [{:g} s, {:g} s): "
                                   "the dynamic figures would measure their sum",
                                   where, static_cast<double>(w.begin) / rate_hz, static_cast<double>(w.end) / rate_hz,
                                   static_cast<double>(other.begin) / rate_hz, static_cast<double>(other.end) / rate_hz));
  seg.signals.push_back(w);
}

Segments split(const Scenario& sc, std::size_t n, double rate_hz, const std::optional<DynamicsTest>& dynamics) {
  Segments seg;
  seg.total = n;
  const CalibrationSpec& c = sc.calibration;
  switch (c.rule) {
    case CalibrationSpec::Rule::Fraction:  // 0 < value < 1: the product is below n
      seg.calibration_end = static_cast<std::size_t>(std::floor(c.value * static_cast<double>(n)));
      seg.rule = fmt::format("fraction {:g}{}", c.value, c.line ? "" : " (default)");
      break;
    case CalibrationSpec::Rule::Seconds:
      seg.calibration_end = sample_at(c.value, rate_hz, n + 1);
      seg.rule = fmt::format("seconds {:g}", c.value);
      break;
    case CalibrationSpec::Rule::Samples:
      seg.calibration_end = static_cast<std::size_t>(c.value);
      seg.rule = fmt::format("samples {}", seg.calibration_end);
      break;
  }
  const std::string where = fmt::format("{}{}: calibration", sc.file.string(), c.line ? fmt::format(":{}", c.line) : "");
  if (seg.calibration_end < kMinCalibrationSamples)
    throw PhaseError(Phase::calibrate, fmt::format("{}: the calibration segment ({}) has {} samples, fewer than {}",
                                                   where, seg.rule, seg.calibration_end, kMinCalibrationSamples));
  if (seg.calibration_end > n || n - seg.calibration_end < kMinScoredSamples)
    throw PhaseError(Phase::calibrate,
                     fmt::format("{}: of {} samples, {} leaves {} to score, fewer than {}", where, n, seg.rule,
                                 seg.calibration_end > n ? 0 : n - seg.calibration_end, kMinScoredSamples));
  for (std::size_t i = 0; i < sc.signals.size(); ++i) {
    const SignalSpec& s = sc.signals[i];
    Window w;
    w.begin = sample_at(s.start_s, rate_hz, n);
    const bool ends = s.kind != SignalSpec::Kind::Ramp && s.duration_s > 0;  // a ramp holds its value
    w.end = ends ? sample_at(s.start_s + s.duration_s, rate_hz, n) : n;
    if (w.size() == 0) continue;  // starts after the record
    if (w.begin < seg.calibration_end)
      throw PhaseError(Phase::calibrate,
                       fmt::format("{}: signals[{}] starts at {:g} s, inside the calibration segment [0, {:g} s) ({}): the "
                                   "calibration must see the gyro at rest; start the signal later or shorten [calibration]",
                                   sc.file.string(), i, s.start_s, static_cast<double>(seg.calibration_end) / rate_hz,
                                   seg.rule));
    seg.signals.push_back(w);
  }
  if (dynamics) add_dynamics_window(sc, *dynamics, rate_hz, seg);
  return seg;
}

// Why a fit did not converge, in the fitter's own terms: "(Newton decrement ..., tolerance ...)".
std::string not_converged_text(const an::ArmaFit& fit) {
  const bool hessian_ok = std::none_of(fit.ar_se.begin(), fit.ar_se.end(), [](double v) { return std::isnan(v); }) &&
                          std::none_of(fit.ma_se.begin(), fit.ma_se.end(), [](double v) { return std::isnan(v); });
  return fmt::format("(Newton decrement {:.3g} nats, tolerance {:g}{})", fit.newton_decrement,
                     an::FitOptions{}.tolerance, hessian_ok ? "" : "; the log-likelihood Hessian is not positive definite");
}

ModelChoice::Candidate candidate_of(const std::string& order, const an::ArmaFit& fit) {
  ModelChoice::Candidate c;
  c.order = order;
  c.converged = fit.converged;
  c.loglik = fit.loglik;
  c.bic = fit.bic;
  c.residual_variance = fit.residual_variance;
  if (!fit.converged) c.why = "did not converge " + not_converged_text(fit);
  return c;
}

void use_fit(Calibration& cal, an::ArmaFit fit, const ModelChoice& choice) {
  cal.phi = fit.ar;
  cal.theta = fit.ma;
  cal.sigma2 = fit.sigma2;
  cal.residual_variance = fit.residual_variance;
  cal.model_source = "fit " + fit.name() + (choice.fallback ? fmt::format(" (fit_fallback {})", choice.rule) : "");
  cal.fit = std::move(fit);
  cal.choice = choice;
}

// model = "fit": the stated order, or, when it does not converge or is refused, the scenario's
// fallback among its candidate orders. Every failure names the orders and why.
void fit_model(const Scenario& sc, std::span<const double> residual, Calibration& cal) {
  const FilterSpec& f = sc.filter;
  const std::size_t n = residual.size();
  ModelChoice choice;
  choice.stated = f.fit;
  choice.rule = f.fit_fallback;
  std::optional<an::ArmaFit> stated;
  choice.stated_fit.order = f.fit;
  try {
    stated = an::fit_arma(residual, f.fit_order);
    choice.stated_fit = candidate_of(f.fit, *stated);
    if (!stated->converged)
      choice.reason = fmt::format("{} did not converge on the {} calibration samples {}", f.fit, n, not_converged_text(*stated));
  } catch (const std::invalid_argument& e) {
    choice.stated_fit.why = fmt::format("refused: {}", e.what());
    choice.reason = fmt::format("the fitter refused {} on the {} calibration samples: {}", f.fit, n, e.what());
  }
  if (stated && stated->converged) {
    choice.used = f.fit;
    use_fit(cal, std::move(*stated), choice);
    return;
  }
  if (f.fit_fallback == "error")
    throw PhaseError(Phase::calibrate, fmt::format("model fit: {}; filter.fit_fallback = \"error\" (\"bic\" or "
                                                   "\"paper_rule\" would use the best converged candidate order instead)",
                                                   choice.reason));
  // The candidates together (they share the nested fits); one at a time when the fitter refuses
  // any, so each refusal is told apart.
  std::vector<std::optional<an::ArmaFit>> fits(f.fit_candidate_orders.size());
  std::vector<std::string> refused(fits.size());
  try {
    auto all = an::fit_arma_models(residual, f.fit_candidate_orders);
    for (std::size_t i = 0; i < fits.size(); ++i) fits[i] = std::move(all[i]);
  } catch (const std::invalid_argument&) {
    for (std::size_t i = 0; i < fits.size(); ++i) {
      try {
        fits[i] = an::fit_arma(residual, f.fit_candidate_orders[i]);
      } catch (const std::invalid_argument& e) {
        refused[i] = fmt::format("refused: {}", e.what());
      }
    }
  }
  std::vector<an::ArmaFit> converged;
  std::vector<std::size_t> index;  // converged[j] is candidate index[j]
  for (std::size_t i = 0; i < fits.size(); ++i) {
    const std::string order = arma_order_name(f.fit_candidate_orders[i]);
    ModelChoice::Candidate c;
    c.order = order;
    c.why = refused[i];
    if (fits[i]) {
      c = candidate_of(order, *fits[i]);
      if (c.converged) {
        converged.push_back(*fits[i]);
        index.push_back(i);
      }
    }
    choice.candidates.push_back(std::move(c));
  }
  if (converged.empty()) {
    std::string each;
    for (const auto& c : choice.candidates) each += fmt::format("{}{} {}", each.empty() ? "" : "; ", c.order, c.why);
    throw PhaseError(Phase::calibrate, fmt::format("model fit: {}; and no candidate order of filter.fit_fallback = \"{}\" "
                                                   "converged either: {}",
                                                   choice.reason, f.fit_fallback, each));
  }
  const an::ModelSelection sel = an::select_model(converged, f.fit_fallback == "bic" ? "bic" : "paper");
  choice.fallback = true;
  choice.used = choice.candidates[index[sel.chosen]].order;
  choice.reason += fmt::format("; {} chosen by {} among the {} of {} candidate orders that converged", choice.used,
                               f.fit_fallback == "bic" ? "the smallest BIC" : "the paper's rule (the smallest residual variance)",
                               converged.size(), choice.candidates.size());
  use_fit(cal, std::move(converged[sel.chosen]), choice);
}

nlohmann::json number_or_null(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); }

std::string coefficients_text(const nlohmann::json& v) {
  std::string t;
  if (!v.is_array()) return t;
  for (const auto& x : v) t += fmt::format("{}{}", t.empty() ? "" : ", ", x.is_number() ? fmt::format("{:.6g}", x.get<double>()) : "?");
  return t;
}

}  // namespace

std::vector<Window> Segments::quiet(std::size_t settle) const {
  std::vector<Window> out;
  std::size_t from = calibration_end;
  std::vector<Window> busy = signals;
  std::sort(busy.begin(), busy.end(), [](const Window& a, const Window& b) { return a.begin < b.begin; });
  for (const auto& b : busy) {
    if (b.begin > from) out.push_back({from, b.begin});
    from = std::max(from, std::min(total, b.end + settle));
  }
  if (from < total) out.push_back({from, total});
  return out;
}

nlohmann::json Segments::to_json(double rate_hz, std::size_t settle) const {
  auto window = [&](const Window& w) {
    return nlohmann::json{{"first", w.begin}, {"samples", w.size()}, {"start_s", static_cast<double>(w.begin) / rate_hz},
                          {"duration_s", static_cast<double>(w.size()) / rate_hz}};
  };
  nlohmann::json j;
  j["rule"] = rule;
  j["calibration"] = window({0, calibration_end});
  j["scored"] = window(scored());
  nlohmann::json sig = nlohmann::json::array(), q = nlohmann::json::array();
  for (const auto& w : signals) sig.push_back(window(w));
  std::size_t quiet_samples = 0;
  for (const auto& w : quiet(settle)) {
    q.push_back(window(w));
    quiet_samples += w.size();
  }
  j["signals"] = std::move(sig);
  j["settle_samples"] = settle;
  j["quiet"] = std::move(q);
  j["quiet_samples"] = quiet_samples;
  return j;
}

double Calibration::trend_at(double t) const {
  double v = 0, p = 1;
  for (double c : trend.coefficients) {
    v += c * p;
    p *= t;
  }
  return v;
}

Calibration calibrate_phase(const Scenario& sc, const SourceRecord& src) {
  Calibration cal;
  cal.segments = split(sc, src.measured.size(), src.rate_hz, src.dynamics);
  const std::span<const double> calib(src.measured.data(), cal.segments.calibration_end);
  // The paper's section-3 pre-processing on the calibration segment: mean and F-tested trend.
  an::DetrendOptions detrend_options;
  detrend_options.degree = sc.calibration.trend_degree;  // unset: the paper's F-test
  an::DetrendResult dt = an::detrend(calib, src.rate_hz, detrend_options);
  cal.trend = dt.trend;
  const FilterSpec& f = sc.filter;
  if (f.model == "fit") {
    fit_model(sc, dt.residual, cal);
  } else {
    an::DriftModel m = f.model == "paper" ? an::paper_model() : an::read_model_file(f.model);
    cal.phi = m.ar;
    cal.theta = m.ma;
    cal.sigma2 = m.sigma2;
    cal.model_source = f.model == "paper" ? "paper" : f.model;
  }
  if (f.r_rule == "residual" && !cal.residual_variance) {
    auto res = an::arma_residuals(dt.residual, cal.phi, cal.theta);
    cal.residual_variance = variance_of(res);
  }
  return cal;
}

nlohmann::json ModelChoice::to_json() const {
  auto candidate = [](const Candidate& c) {
    return nlohmann::json{{"order", c.order}, {"converged", c.converged}, {"loglik", number_or_null(c.loglik)},
                          {"bic", number_or_null(c.bic)}, {"residual_variance", number_or_null(c.residual_variance)},
                          {"why", c.why}};
  };
  nlohmann::json cands = nlohmann::json::array();
  for (const auto& c : candidates) cands.push_back(candidate(c));
  return {{"stated", stated}, {"used", used},       {"rule", rule},
          {"fallback", fallback}, {"reason", reason}, {"stated_fit", candidate(stated_fit)},
          {"candidates", std::move(cands)}};
}

void add_fit_metrics(const Calibration& cal, MetricSheet& sheet) {
  if (!cal.fit) {
    sheet.explain_absent("fit_fallback", fmt::format("the model is not fitted (model: {})", cal.model_source));
    return;
  }
  const an::ArmaFit& fit = *cal.fit;
  auto numbers = [](const std::vector<double>& v) {
    nlohmann::json a = nlohmann::json::array();
    for (double x : v) a.push_back(number_or_null(x));
    return a;
  };
  sheet.add("model_loglik", fit.loglik,
            {{"name", fit.name()}, {"ar", fit.ar}, {"ma", fit.ma}, {"sigma2", fit.sigma2}, {"ar_se", numbers(fit.ar_se)},
             {"ma_se", numbers(fit.ma_se)}, {"converged", fit.converged}, {"newton_decrement", number_or_null(fit.newton_decrement)},
             {"n", fit.n}, {"ridge_note", fit.ridge_note}});
  if (cal.choice) {
    nlohmann::json d = cal.choice->to_json();
    d["ar"] = fit.ar;
    d["ma"] = fit.ma;
    d["sigma2"] = fit.sigma2;
    sheet.add("fit_fallback", cal.choice->fallback ? 1.0 : 0.0, std::move(d));
  }
}

std::string model_summary(std::span<const rig::db::Metric> metrics) {
  const rig::db::Metric *loglik = nullptr, *fallback = nullptr, *q = nullptr;
  for (const auto& m : metrics) {
    if (m.name == "model_loglik") loglik = &m;
    if (m.name == "fit_fallback") fallback = &m;
    if (m.name == "filter_q") q = &m;
  }
  if (!loglik || !loglik->detail.is_object()) {
    if (q && q->detail.is_object() && q->detail.contains("model") && q->detail["model"].is_string())
      return q->detail["model"].get<std::string>();
    return {};
  }
  const auto& d = loglik->detail;
  std::string t = fmt::format("{} fitted", d.value("name", std::string("?")));
  if (d.contains("ar") && !d["ar"].empty()) t += fmt::format(", phi = ({})", coefficients_text(d["ar"]));
  if (d.contains("ma") && !d["ma"].empty()) t += fmt::format(", theta = ({})", coefficients_text(d["ma"]));
  if (d.contains("sigma2") && d["sigma2"].is_number()) t += fmt::format(", sigma2 = {:.6g}", d["sigma2"].get<double>());
  if (fallback && fallback->detail.is_object()) {
    const auto& f = fallback->detail;
    if (f.value("fallback", false))
      t += fmt::format("; fallback ({}): {}", f.value("rule", std::string("?")), f.value("reason", std::string()));
    else
      t += " (the stated order)";
  }
  return t;
}

}  // namespace rig::core
