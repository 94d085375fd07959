// Phase "calibrate": the held-out split. Bias, trend and the drift model (fit, or the paper's or
// a file's coefficients) come from the calibration segment alone; nothing judged is computed on
// it, so a filter that does not follow its input cannot pass mean preservation by construction.
#include <algorithm>
#include <cmath>
#include <regex>

#include <fmt/format.h>

#include "rig/analysis/model_file.hpp"
#include "rig/core/phases.hpp"
#include "rig/core/scoring.hpp"
#include "rig/support/errors.hpp"

namespace rig::core {
namespace {

namespace an = rig::analysis;

an::ArmaOrder parse_order(const std::string& text, const Scenario& sc) {
  std::smatch m;
  static const std::regex arma(R"(ARMA\((\d),(\d)\))"), ar(R"(AR\((\d)\))"), ma(R"(MA\((\d)\))");
  if (std::regex_match(text, m, arma)) return {std::stoi(m[1]), std::stoi(m[2])};
  if (std::regex_match(text, m, ar)) return {std::stoi(m[1]), 0};
  if (std::regex_match(text, m, ma)) return {0, std::stoi(m[1])};
  throw InputError(sc.file.string(), std::nullopt, "filter.fit",
                   fmt::format("expected an order like \"ARMA(2,1)\" or \"AR(2)\", got \"{}\"", text));
}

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
  an::DetrendResult dt = an::detrend(calib, src.rate_hz);
  cal.trend = dt.trend;
  const FilterSpec& f = sc.filter;
  if (f.model == "fit") {
    an::ArmaFit fit = an::fit_arma(dt.residual, parse_order(f.fit, sc));
    if (!fit.converged)
      throw PhaseError(Phase::calibrate, fmt::format("model fit: {} did not converge on the {} calibration samples",
                                                     fit.name(), calib.size()));
    cal.phi = fit.ar;
    cal.theta = fit.ma;
    cal.sigma2 = fit.sigma2;
    cal.residual_variance = fit.residual_variance;
    cal.model_source = "fit " + fit.name();
    cal.fit = std::move(fit);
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

}  // namespace rig::core
