// `rig analyze`: the paper's sections 2-4 on a drift record — the checks (zero mean, runs test,
// chi-square) before and after pre-processing (mean and polynomial trend removal), ARMA fits of
// a model set with a Table-1-style comparison, model selection, and optionally the chosen model
// as a TOML file. Text on stdout, or one JSON document with --json (fields: docs/analysis.md).
#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <cctype>
#include <cmath>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "rig/analysis/arma.hpp"
#include "rig/analysis/detrend.hpp"
#include "rig/analysis/model_file.hpp"
#include "rig/analysis/record_io.hpp"
#include "rig/analysis/stats.hpp"
#include "rig/cli/command.hpp"
#include "rig/cli/flag_checks.hpp"
#include "rig/support/checked_number.hpp"
#include "rig/support/errors.hpp"
#include "rig/support/output_file.hpp"
#include "rig/support/paper_figures.hpp"
#include "rig/support/text.hpp"
#include "rig/support/input_limits.hpp"

// Named per command so the commands compile as one unity source (rig/cli/CMakeLists.txt).
namespace rig_cmd_analyze {
namespace {

using namespace rig::analysis;
using nlohmann::json;

struct Opts {
  std::string file;
  std::optional<double> rate_hz;
  std::string format = "auto";
  std::optional<std::string> column;
  std::string detrend = "auto";
  std::size_t intervals = 20;
  std::size_t bins = 20;
  double alpha = 0.05;
  double detrend_alpha = 0.01;
  std::string models = "AR(1),AR(2),AR(3),ARMA(1,1),ARMA(2,1)";
  std::string select = "paper";
  std::string model_out;
  std::size_t lb_lags = 20;
  bool json = false;
};

// "AR(1),ARMA(2,1), MA(1)": commas inside parentheses belong to the order.
std::vector<ArmaOrder> parse_models(const std::string& text) {
  std::vector<std::string> items;
  std::string cur;
  int depth = 0;
  for (char c : text) {
    if (c == '(') ++depth;
    if (c == ')') --depth;
    if (c == ',' && depth == 0) {
      items.push_back(cur);
      cur.clear();
    } else if (!std::isspace(static_cast<unsigned char>(c))) {
      cur += static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
    }
  }
  items.push_back(cur);
  std::vector<ArmaOrder> orders;
  for (const auto& item : items) {
    int p = -1, q = -1;
    char tail = 0;
    if (std::sscanf(item.c_str(), "ARMA(%d,%d)%c", &p, &q, &tail) == 2) {
    } else if (std::sscanf(item.c_str(), "AR(%d)%c", &p, &tail) == 1) {
      q = 0;
    } else if (std::sscanf(item.c_str(), "MA(%d)%c", &q, &tail) == 1) {
      p = 0;
    } else {
      throw rig::InputError("--models", fmt::format("cannot read model '{}' (expected AR(p), MA(q) or ARMA(p,q))", item));
    }
    if (p < 0 || q < 0 || p > kMaxArOrder || q > kMaxMaOrder || p + q == 0)
      throw rig::InputError("--models", fmt::format("model '{}' outside the supported orders (p <= {}, q <= {}, p + q >= 1)",
                                                    item, kMaxArOrder, kMaxMaOrder));
    orders.push_back({p, q});
  }
  return orders;
}

json runs_json(const RunsTest& t) {
  return {{"sequence", t.sequence},
          {"statistic", t.runs},
          {"runs", t.runs},
          {"n", t.n},
          {"n_above", t.n_above},
          {"n_below", t.n_below},
          {"ties_dropped", t.ties_dropped},
          {"median", t.median},
          {"expected_runs", t.expected_runs},
          {"variance_runs", t.variance_runs},
          {"acceptance", {{"lower_exclusive", t.r_lower}, {"upper_inclusive", t.r_upper}}},
          {"exact", t.exact},
          {"p_value", t.p_value},
          {"alpha", t.alpha},
          {"pass", t.pass}};
}

json chi_json(const ChiSquareTest& t) {
  return {{"rule", to_string(t.rule)},
          {"statistic", t.statistic},
          {"critical_value", t.critical_value},
          {"dof", t.dof},
          {"p_value", t.p_value},
          {"bins_requested", t.bins_requested},
          {"bins", t.bins},
          {"mean", t.mean},
          {"std_dev", t.std_dev},
          {"alpha", t.alpha},
          {"pass", t.pass}};
}

struct Checks {
  ZeroMeanTest zero_mean;
  StationarityTest stationarity;
  ChiSquareTest chi_probability;
  ChiSquareTest chi_width;
  Quantization quantization;
  std::optional<ChiSquareTest> chi_levels;  // when the series is quantized
  bool pass() const { return zero_mean.pass && stationarity.pass && chi_probability.pass; }
};

Checks run_checks(std::span<const double> x, const Opts& o, const std::string& what) {
  try {
    Checks c;
    c.zero_mean = zero_mean_test(x, o.alpha);
    c.stationarity = stationarity_test(x, o.intervals, o.alpha);
    c.chi_probability = chi_square_normal_test(x, o.bins, BinRule::kEqualProbability, o.alpha);
    c.chi_width = chi_square_normal_test(x, o.bins, BinRule::kEqualWidth, o.alpha);
    c.quantization = detect_quantization(x);
    if (c.quantization.quantized && c.quantization.span_levels >= 4)
      c.chi_levels = chi_square_normal_lsb_test(x, c.quantization, o.alpha);
    return c;
  } catch (const std::invalid_argument& e) {
    throw rig::InputError(o.file, fmt::format("checks of the {} series: {}", what, e.what()));
  }
}

json checks_json(const Checks& c) {
  const auto& z = c.zero_mean;
  json runs = runs_json(c.stationarity.mean_square);
  runs["intervals"] = c.stationarity.intervals;
  runs["interval_length"] = c.stationarity.interval_length;
  runs["interval_means"] = runs_json(c.stationarity.mean);
  runs["interval_variances"] = runs_json(c.stationarity.variance);
  json chi = chi_json(c.chi_probability);
  chi["equal_width"] = chi_json(c.chi_width);
  chi["quantization_levels"] = c.chi_levels ? chi_json(*c.chi_levels) : json(nullptr);
  const auto& q = c.quantization;
  json quant = q.quantized ? json{{"quantized", true}, {"lsb", q.lsb}, {"offset", q.offset}, {"levels", q.levels},
                                  {"span_levels", q.span_levels}, {"max_deviation", q.max_deviation}}
                           : json{{"quantized", false}, {"reason", q.reason}};
  return {{"zero_mean",
           {{"statistic", z.t_statistic},
            {"p_value", z.p_value},
            {"dof", z.dof},
            {"mean", z.mean},
            {"std_dev", z.std_dev},
            {"std_error", z.std_error},
            {"n", z.n},
            {"alpha", z.alpha},
            {"pass", z.pass},
            {"effective",
             {{"tau", z.tau},
              {"n", z.effective_n},
              {"std_error", z.effective_std_error},
              {"statistic", z.effective_t_statistic},
              {"p_value", z.effective_p_value},
              {"pass", z.effective_pass}}}}},
          {"runs", runs},
          {"chi_square", chi},
          {"quantization", quant},
          {"pass", c.pass()}};
}

std::string verdict(bool pass) { return pass ? "pass" : "FAIL"; }

void print_checks(const std::string& title, const Checks& c) {
  const auto& z = c.zero_mean;
  fmt::print("\n{}\n", title);
  fmt::print("  zero mean      t = {:.4g} (dof {:.0f}), p = {:.4g}  -> {}   [mean {:.6g}, se {:.3g}]\n", z.t_statistic,
             z.dof, z.p_value, verdict(z.pass), z.mean, z.std_error);
  fmt::print("                 autocorrelation-corrected: tau = {:.3g}, n_eff = {:.0f}, t = {:.4g}, p = {:.4g} -> {}\n",
             z.tau, z.effective_n, z.effective_t_statistic, z.effective_p_value, verdict(z.effective_pass));
  auto runs_line = [](const char* name, const RunsTest& r) {
    fmt::print("  runs ({:<11}) r = {:>3}, accept {} < r <= {} ({}), E = {:.3g}, p = {:.3g}  -> {}\n", name, r.runs,
               r.r_lower, r.r_upper, r.exact ? "exact" : "normal approx.", r.expected_runs, r.p_value, verdict(r.pass));
  };
  fmt::print("  stationarity   {} intervals of {} samples, runs above/below the median:\n", c.stationarity.intervals,
             c.stationarity.interval_length);
  runs_line("mean square", c.stationarity.mean_square);
  runs_line("mean", c.stationarity.mean);
  runs_line("variance", c.stationarity.variance);
  std::vector<const ChiSquareTest*> chis{&c.chi_probability, &c.chi_width};
  if (c.chi_levels) chis.push_back(&*c.chi_levels);
  for (const auto* t : chis)
    fmt::print("  chi-square     {:<19} chi2 = {:.4g}, {} bins, dof {:.0f}, critical {:.4g}, p = {:.3g}  -> {}{}\n",
               to_string(t->rule), t->statistic, t->bins, t->dof, t->critical_value, t->p_value, verdict(t->pass),
               t->rule == BinRule::kQuantizationLevels ? "  (one cell per level)" : "");
  if (c.quantization.quantized)
    fmt::print("  quantization   step {:g} ({} levels occupied): the equal-probability edges split levels, so that\n"
               "                 statistic measures the binning; the level-aligned cells test the distribution\n",
               c.quantization.lsb, c.quantization.levels);
}

struct ModelRow {
  ArmaOrder order;
  std::optional<ArmaFit> fit;
  std::string error;
  std::optional<PortmanteauTest> ljung_box, box_pierce;
};

json portmanteau_json(const std::optional<PortmanteauTest>& t) {
  if (!t) return nullptr;
  return {{"statistic", t->statistic}, {"lags", t->lags}, {"fitted_parameters", t->fitted}, {"dof", t->dof},
          {"critical_value", t->critical_value}, {"p_value", t->p_value}, {"alpha", t->alpha}, {"pass", t->pass}};
}

json model_json(const ModelRow& row) {
  if (!row.fit) {
    return {{"name", model_name(row.order.p, row.order.q)}, {"p", row.order.p}, {"q", row.order.q}, {"converged", false},
            {"error", row.error}, {"warnings", json::array({row.error})}};
  }
  const ArmaFit& f = *row.fit;
  auto roots = [](const std::vector<std::complex<double>>& r) {
    json a = json::array();
    for (const auto& z : r) a.push_back({{"re", z.real()}, {"im", z.imag()}, {"abs", std::abs(z)}});
    return a;
  };
  auto num_or_null = [](const std::vector<double>& v) {
    json a = json::array();
    for (double d : v) a.push_back(std::isfinite(d) ? json(d) : json(nullptr));
    return a;
  };
  return {{"name", f.name()},
          {"p", f.p},
          {"q", f.q},
          {"ar", f.ar},
          {"ma", f.ma},
          {"ar_se", num_or_null(f.ar_se)},
          {"ma_se", num_or_null(f.ma_se)},
          {"sigma2", f.sigma2},
          {"loglik", f.loglik},
          {"aic", f.aic},
          {"bic", f.bic},
          {"n", f.n},
          {"residual_mean", f.residual_mean},
          {"residual_variance", f.residual_variance},
          {"ar_roots", roots(f.ar_roots)},
          {"ma_roots", roots(f.ma_roots)},
          {"stationary", f.stationary},
          {"invertible", f.invertible},
          {"converged", f.converged},
          {"iterations", f.iterations},
          {"method", f.method},
          {"start", f.start},
          {"newton_decrement", f.newton_decrement},
          {"ridge", f.ridge ? json(f.ridge_note) : json(nullptr)},
          {"ljung_box", portmanteau_json(row.ljung_box)},
          {"box_pierce", portmanteau_json(row.box_pierce)},
          {"warnings", f.warnings}};
}

// The paper's Table 1 against ours: variance of the series over that of the ARMA(2,1) one-step
// prediction errors. The paper's 38x cannot come from one-step errors of its own model, whose
// gamma(0) / sigma2 (the ratio those errors give on any long record of it) is barely above 1.
struct Table1 {
  static constexpr double kPaperSeriesVariance = rig::paper::kTable1SeriesVariance,
                          kPaperResidualVariance = rig::paper::kTable1ResidualVariance;
  double paper_ratio = kPaperSeriesVariance / kPaperResidualVariance;
  double paper_model_ratio = 0.0;  // gamma(0) / sigma2 of phi = (1.023, -0.042), theta = -0.997
  std::optional<std::string> model;  // ours: ARMA(2,1) when fitted, else the selected model
  double series_variance = 0.0, residual_variance = 0.0, ratio = 0.0;
};
Table1 table1(double pre_variance, const std::vector<ArmaFit>& fits, std::optional<std::size_t> chosen) {
  Table1 t;
  const std::vector<double> ar(rig::paper::kAr.begin(), rig::paper::kAr.end()),
      ma(rig::paper::kMa.begin(), rig::paper::kMa.end());
  t.paper_model_ratio = arma_autocovariance(ar, ma, 1.0, 0)[0];
  const ArmaFit* f = nullptr;
  for (const auto& fit : fits)
    if (fit.p == 2 && fit.q == 1) f = &fit;
  if (!f && chosen) f = &fits[*chosen];
  if (f) {
    t.model = f->name();
    t.series_variance = pre_variance;
    t.residual_variance = f->residual_variance;
    t.ratio = pre_variance / f->residual_variance;
  }
  return t;
}
const char* kTable1Reason =
    "the paper's own ARMA(2,1) gives one-step prediction errors whose variance is its series' variance divided by "
    "gamma(0)/sigma2 = {:.4f}: a series so nearly white cannot have one-step errors 38x smaller, so the paper's "
    "Table 1 figure is not reproducible as one-step prediction errors (the paper does not say how it was computed)";

// Refused before anything is read or written: a --model-out that is the record, an out-of-range
// --column index.
void check_paths_and_column(const Opts& o) {
  rig::OutputCheck().input("FILE", o.file).output("--model-out", o.model_out).verify();
  if (o.column) rig::check_column_text(*o.column, {"--column", {}, ""});
}

int run(const Opts& o) {
  check_paths_and_column(o);
  if (!(o.alpha > 0.0 && o.alpha < 1.0)) throw rig::InputError("--alpha", fmt::format("must be in (0, 1), got {}", o.alpha));
  if (o.intervals < 4) throw rig::InputError("--intervals", "must be at least 4");
  if (o.bins < 4) throw rig::InputError("--bins", "must be at least 4 (dof = bins - 3)");
  if (o.select != "paper" && o.select != "bic") throw rig::InputError("--select", fmt::format("'{}': expected paper or bic", o.select));
  DetrendOptions dopt;
  dopt.alpha = o.detrend_alpha;
  if (o.detrend != "auto") {
    if (o.detrend != "0" && o.detrend != "1" && o.detrend != "2")
      throw rig::InputError("--detrend", fmt::format("'{}': expected auto, 0, 1 or 2", o.detrend));
    dopt.degree = o.detrend[0] - '0';
  }
  const std::vector<ArmaOrder> orders = parse_models(o.models);

  ReadOptions ropt;
  ropt.format = parse_record_format(o.format, "--format");
  ropt.column = o.column;
  ropt.rate_hz = o.rate_hz;
  ropt.min_samples = std::max<std::size_t>({100, 5 * o.bins, 2 * o.intervals});
  const bool trace = std::getenv("RIG_ANALYZE_TRACE") != nullptr;
  auto t_last = std::chrono::steady_clock::now();
  auto lap = [&](const char* what) {
    if (!trace) return;
    const auto now = std::chrono::steady_clock::now();
    fmt::print(stderr, "analyze: {:<14} {:7.1f} ms\n", what, std::chrono::duration<double, std::milli>(now - t_last).count());
    t_last = now;
  };
  const Record rec = read_record(o.file, ropt);
  lap("read");

  const Checks raw = run_checks(rec.values, o, "recorded");
  lap("checks raw");
  DetrendResult pre;
  try {
    pre = rec.time_s ? detrend(rec.values, *rec.time_s, dopt) : detrend(rec.values, rec.rate_hz, dopt);
  } catch (const std::invalid_argument& e) {
    throw rig::InputError(o.file, fmt::format("pre-processing: {}", e.what()));
  }
  lap("detrend");
  const Checks after = run_checks(pre.residual, o, "pre-processed");
  lap("checks after");

  std::vector<ModelRow> rows;
  std::vector<ArmaFit> fits;
  std::vector<std::size_t> fit_row;  // index into rows of each fit
  // All orders in one call: they share the autocovariances and the nested fits. Should that
  // fail as a whole, each order is fitted on its own so one bad order does not hide the others.
  std::vector<ArmaFit> together;
  try {
    together = fit_arma_models(pre.residual, orders);
  } catch (const std::exception&) {
    together.clear();
  }
  for (std::size_t i = 0; i < orders.size(); ++i) {
    ModelRow row{orders[i], std::nullopt, {}, std::nullopt, std::nullopt};
    try {
      row.fit = together.empty() ? fit_arma(pre.residual, orders[i]) : std::move(together[i]);
      const std::size_t fitted = static_cast<std::size_t>(orders[i].p + orders[i].q);
      if (o.lb_lags > fitted && row.fit->residuals.size() > o.lb_lags + 1) {
        auto [lb, bp] = portmanteau_tests(row.fit->residuals, o.lb_lags, fitted, o.alpha);
        row.ljung_box = std::move(lb);
        row.box_pierce = std::move(bp);
      }
      row.fit->residuals = {};  // not needed past here
      fits.push_back(*row.fit);
      fit_row.push_back(rows.size());
    } catch (const std::exception& e) {
      row.error = e.what();
    }
    rows.push_back(std::move(row));
  }
  lap("models");
  std::optional<ModelSelection> sel;
  if (!fits.empty()) sel = select_model(fits, o.select);

  const double raw_mean = mean(rec.values), raw_var = variance(rec.values);
  const double pre_var = variance(pre.residual);
  const std::vector<const char*> units{"units", "units/s", "units/s^2"};

  if (!o.model_out.empty()) {
    if (!sel) throw rig::InputError("--model-out", "no model could be fitted, nothing to write");
    const ArmaFit& f = fits[sel->chosen];
    DriftModel m;
    m.name = f.name();
    m.p = f.p;
    m.q = f.q;
    m.ar = f.ar;
    m.ma = f.ma;
    m.sigma2 = f.sigma2;
    const auto& c = pre.trend.coefficients;
    m.bias = c.size() > 0 ? c[0] : 0.0;
    m.trend_per_s = c.size() > 1 ? c[1] : 0.0;
    m.trend2_per_s2 = c.size() > 2 ? c[2] : 0.0;
    m.rate_hz = rec.rate_hz;
    m.source_path = rec.source;
    m.source_sha256 = rec.sha256;
    m.fit = ModelFitInfo{f.method, f.loglik, f.aic, f.bic, f.residual_variance, f.converged, pre.trend.degree};
    write_model_file(o.model_out, m);
  }

  if (o.json) {
    json doc;
    doc["record"] = {{"source", rec.source},     {"sha256", rec.sha256},     {"column", rec.column},
                     {"samples", rec.values.size()}, {"rate_hz", rec.rate_hz},
                     {"duration_s", static_cast<double>(rec.values.size()) / rec.rate_hz},
                     {"time_column", rec.time_s.has_value()}, {"time_column_name", rec.time_s ? json(rec.time_column) : json(nullptr)},
                     {"time_rule", rec.time_s ? json(rec.time_rule) : json(nullptr)}, {"mean", raw_mean}, {"variance", raw_var}};
    doc["options"] = {{"alpha", o.alpha}, {"intervals", o.intervals}, {"bins", o.bins}, {"detrend", o.detrend},
                      {"detrend_alpha", o.detrend_alpha}, {"select", o.select}, {"models", o.models}};
    doc["checks_raw"] = checks_json(raw);
    doc["checks"] = checks_json(after);
    json tests = json::array();
    for (const auto& t : pre.trend.tests)
      tests.push_back({{"from_degree", t.from_degree}, {"to_degree", t.from_degree + 1}, {"f_statistic", t.f_statistic},
                       {"dof_denominator", t.dof_denominator}, {"p_value", t.p_value}, {"significant", t.significant}});
    doc["trend"] = {{"degree", pre.trend.degree},
                    {"coefficients", pre.trend.coefficients},
                    {"units", std::vector<std::string>(units.begin(), units.begin() + static_cast<std::ptrdiff_t>(pre.trend.coefficients.size()))},
                    {"about", "t = 0 s at the first sample"},
                    {"method", pre.trend.method},
                    {"alpha", pre.trend.alpha},
                    {"tests", tests},
                    {"rss", pre.trend.rss}};
    doc["preprocessed"] = {{"mean", mean(pre.residual)}, {"variance", pre_var}};
    json models = json::array();
    for (const auto& row : rows) models.push_back(model_json(row));
    doc["models"] = models;
    if (sel) {
      doc["selected"] = {{"paper_rule", fits[sel->paper_rule].name()},
                         {"bic", fits[sel->bic].name()},
                         {"rule", sel->used},
                         {"used", fits[sel->chosen].name()}};
    } else {
      doc["selected"] = nullptr;
    }
    const Table1 t1 = table1(pre_var, fits, sel ? std::optional<std::size_t>(sel->chosen) : std::nullopt);
    doc["table1"] = {{"paper", {{"series_variance", Table1::kPaperSeriesVariance},
                                {"residual_variance", Table1::kPaperResidualVariance},
                                {"ratio", t1.paper_ratio}, {"model_ratio", t1.paper_model_ratio}}},
                     {"ours", t1.model ? json{{"model", *t1.model}, {"series_variance", t1.series_variance},
                                              {"residual_variance", t1.residual_variance}, {"ratio", t1.ratio}}
                                       : json(nullptr)},
                     {"reason", fmt::format(fmt::runtime(kTable1Reason), t1.paper_model_ratio)}};
    if (!o.model_out.empty()) doc["model_out"] = o.model_out;
    rig::make_strings_valid_utf8(doc);  // a header or file name that is not UTF-8 (docs/analysis.md)
    fmt::print("{}\n", doc.dump(2));
    return rig::kExitOk;
  }

  fmt::print("record    {} [{}]: {} samples at {} Hz ({:.1f} s){}\n", rec.source, rec.column, rec.values.size(),
             rec.rate_hz, static_cast<double>(rec.values.size()) / rec.rate_hz,
             rec.time_s ? fmt::format(", rate from the time column '{}' ({})", rec.time_column, rec.time_rule) : std::string{});
  fmt::print("sha256    {}\n", rec.sha256);
  print_checks("Checks of the recorded series (section 2):", raw);
  fmt::print("\nPre-processing (section 3): trend of degree {} removed ({})\n", pre.trend.degree, pre.trend.method);
  for (std::size_t i = 0; i < pre.trend.coefficients.size(); ++i)
    fmt::print("  c{} = {:.8g} {}\n", i, pre.trend.coefficients[i], units[i]);
  for (const auto& t : pre.trend.tests)
    fmt::print("  F-test degree {} -> {}: F = {:.4g}, p = {:.3g} -> {}\n", t.from_degree, t.from_degree + 1, t.f_statistic,
               t.p_value, t.significant ? "kept" : "not significant");
  print_checks("Checks after pre-processing:", after);

  fmt::print("\nModels (section 4, Table 1 style; residuals = one-step prediction errors):\n");
  fmt::print("  {:<11} {:>13} {:>13} {:>14} {:>14} {:>14}  {}\n", "", "mean", "variance", "loglik", "AIC", "BIC", "notes");
  fmt::print("  {:<11} {:>13.6g} {:>13.5g}\n", "recorded", raw_mean, raw_var);
  fmt::print("  {:<11} {:>13.4g} {:>13.5g}\n", "pre-proc.", mean(pre.residual), pre_var);
  for (const auto& row : rows) {
    if (!row.fit) {
      fmt::print("  {:<11} fit failed: {}\n", model_name(row.order.p, row.order.q), row.error);
      continue;
    }
    const auto& f = *row.fit;
    std::string notes = f.converged ? "" : "NOT CONVERGED; ";
    for (const auto& w : f.warnings) notes += w + "; ";
    fmt::print("  {:<11} {:>13.4g} {:>13.5g} {:>14.6f} {:>14.6f} {:>14.6f}  {}\n", f.name(), f.residual_mean,
               f.residual_variance, f.loglik, f.aic, f.bic, notes);
  }
  for (const auto& row : rows) {
    if (!row.fit) continue;
    const auto& f = *row.fit;
    std::string coeffs;
    for (std::size_t i = 0; i < f.ar.size(); ++i) coeffs += fmt::format(" phi{}={:.6g}", i + 1, f.ar[i]);
    for (std::size_t i = 0; i < f.ma.size(); ++i) coeffs += fmt::format(" theta{}={:.6g}", i + 1, f.ma[i]);
    fmt::print("  {:<11}{} sigma2={:.6g}\n", f.name(), coeffs, f.sigma2);
  }
  fmt::print("\nResidual whiteness (one-step prediction errors; dof = lags - fitted parameters):\n");
  for (const auto& row : rows) {
    if (!row.fit || !row.ljung_box) continue;
    const auto& lb = *row.ljung_box;
    const auto& bp = *row.box_pierce;
    fmt::print("  {:<11} Ljung-Box Q = {:.4g} ({} lags, dof {:.0f}), p = {:.3g} -> {};  Box-Pierce Q = {:.4g}, p = {:.3g} -> {}\n",
               row.fit->name(), lb.statistic, lb.lags, lb.dof, lb.p_value, verdict(lb.pass), bp.statistic, bp.p_value,
               verdict(bp.pass));
  }
  for (const auto& row : rows)
    if (row.fit && row.fit->ridge) fmt::print("  {:<11} {}\n", row.fit->name(), row.fit->ridge_note);
  {
    const Table1 t1 = table1(pre_var, fits, sel ? std::optional<std::size_t>(sel->chosen) : std::nullopt);
    fmt::print("\nTable 1 beside the paper's (series variance / {} residual variance):\n", t1.model.value_or("model"));
    fmt::print("  paper        {:.5g} / {:.5g} = {:.1f}x\n", Table1::kPaperSeriesVariance, Table1::kPaperResidualVariance,
               t1.paper_ratio);
    if (t1.model)
      fmt::print("  this record  {:.5g} / {:.5g} = {:.3f}x\n", t1.series_variance, t1.residual_variance, t1.ratio);
    fmt::print("  Why not 38x: {}\n", fmt::format(fmt::runtime(kTable1Reason), t1.paper_model_ratio));
  }
  if (sel) {
    fmt::print("\nSelected: {} (rule '{}'); smallest residual variance (paper): {}; smallest BIC: {}\n",
               fits[sel->chosen].name(), sel->used, fits[sel->paper_rule].name(), fits[sel->bic].name());
  } else {
    fmt::print("\nNo model could be fitted.\n");
  }
  if (!o.model_out.empty()) fmt::print("Model written to {}\n", o.model_out);
  return rig::kExitOk;
}

const bool registered = rig::cli::register_command(
    {20, "analyze", "Analyse a drift record: checks, pre-processing, ARMA models (the paper's sections 2-4)",
     [](CLI::App& sub) -> rig::cli::Runner {
       auto o = std::make_shared<Opts>();
       sub.add_option("file", o->file, "record: CSV, or raw f32/f64 (see --format)")->required();
       sub.add_option("--rate", o->rate_hz, "sample rate, Hz (needed without a time column)")->check(rig::cli::positive_finite());
       sub.add_option("--format", o->format, "csv, f32, f64 or auto (by extension .f32/.f64)")->capture_default_str();
       sub.add_option("--column", o->column, "CSV value column: 0-based index or header name");
       sub.add_option("--detrend", o->detrend, "trend degree: auto (F-test), 0, 1 or 2")->capture_default_str();
       sub.add_option("--detrend-alpha", o->detrend_alpha, "level of the trend-degree F-test")
           ->capture_default_str()
           ->check(rig::cli::open_unit_interval());
       sub.add_option("--intervals", o->intervals, "intervals of the runs test")
           ->capture_default_str()
           ->check(rig::cli::integer_in<std::size_t>(1, rig::kMaxRecordSamples));
       sub.add_option("--bins", o->bins, "chi-square bins")->capture_default_str()->check(rig::cli::integer_in<std::size_t>(1, rig::kMaxRecordSamples));
       sub.add_option("--alpha", o->alpha, "level of the checks")->capture_default_str()->check(rig::cli::open_unit_interval());
       sub.add_option("--models", o->models, "models to fit, e.g. \"AR(1),ARMA(2,1)\"")->capture_default_str();
       sub.add_option("--select", o->select, "model selection: paper (smallest residual variance) or bic")
           ->capture_default_str();
       sub.add_option("--model-out", o->model_out, "write the selected model to this TOML file");
       sub.add_option("--lb-lags", o->lb_lags, "lags of the Ljung-Box / Box-Pierce tests on each model's residuals")
           ->capture_default_str();
       sub.add_flag("--json", o->json, "one JSON document on stdout");
       return [o] { return run(*o); };
     }});

}  // namespace
}  // namespace rig_cmd_analyze
