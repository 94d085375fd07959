#include "rig/analysis/model_file.hpp"

#include <cmath>
#include <fstream>
#include <set>
#include <sstream>

#include <fmt/format.h>
#include <toml++/toml.h>

#include "rig/analysis/record_io.hpp"
#include "rig/analysis/synth.hpp"
#include "rig/support/errors.hpp"
#include "rig/support/input_limits.hpp"
#include "rig/support/output_file.hpp"
#include "rig/support/text.hpp"

namespace rig::analysis {
namespace {

std::optional<std::size_t> line_of(const toml::node* node) {
  if (!node) return std::nullopt;
  const auto line = node->source().begin.line;
  return line == 0 ? std::nullopt : std::optional<std::size_t>(line);
}

class Reader {
 public:
  explicit Reader(std::string source) : source_(std::move(source)) {}

  [[noreturn]] void fail(const toml::node* at, const std::string& key, const std::string& reason) const {
    throw InputError(source_, line_of(at), key, reason);
  }

  const toml::table* table(const toml::table& root, const char* key, bool required) const {
    const toml::node* n = root.get(key);
    if (!n) {
      if (required) fail(&root, key, "missing table");
      return nullptr;
    }
    if (!n->is_table()) fail(n, key, "must be a table");
    return n->as_table();
  }

  void only_keys(const toml::table& t, const std::string& prefix, std::set<std::string> allowed) const {
    for (const auto& [k, v] : t) {
      const std::string key(k.str());
      if (!allowed.count(key)) fail(&v, prefix + key, "unknown key");
    }
  }

  const toml::node* need(const toml::table& t, const std::string& prefix, const char* key) const {
    const toml::node* n = t.get(key);
    if (!n) fail(&t, prefix + key, "missing key");
    return n;
  }

  double number(const toml::node* n, const std::string& key) const {
    double v = 0.0;
    if (const auto* f = n->as_floating_point()) v = f->get();
    else if (const auto* i = n->as_integer()) v = static_cast<double>(i->get());
    else fail(n, key, "must be a number");
    if (!std::isfinite(v)) fail(n, key, "must be finite");
    return v;
  }

  double number(const toml::table& t, const std::string& prefix, const char* key) const {
    return number(need(t, prefix, key), prefix + key);
  }

  std::optional<double> optional_number(const toml::table& t, const std::string& prefix, const char* key) const {
    const toml::node* n = t.get(key);
    if (!n) return std::nullopt;
    return number(n, prefix + key);
  }

  std::int64_t integer(const toml::table& t, const std::string& prefix, const char* key) const {
    const toml::node* n = need(t, prefix, key);
    const auto* i = n->as_integer();
    if (!i) fail(n, prefix + key, "must be an integer");
    return i->get();
  }

  std::string string(const toml::table& t, const std::string& prefix, const char* key, bool required) const {
    const toml::node* n = t.get(key);
    if (!n) {
      if (required) fail(&t, prefix + key, "missing key");
      return {};
    }
    const auto* s = n->as_string();
    if (!s) fail(n, prefix + key, "must be a string");
    return s->get();
  }

  std::vector<double> numbers(const toml::table& t, const std::string& prefix, const char* key) const {
    const toml::node* n = need(t, prefix, key);
    const auto* a = n->as_array();
    if (!a) fail(n, prefix + key, "must be an array of numbers");
    std::vector<double> out;
    for (std::size_t i = 0; i < a->size(); ++i) out.push_back(number(a->get(i), fmt::format("{}{}[{}]", prefix, key, i)));
    return out;
  }

 private:
  std::string source_;
};

}  // namespace

std::string model_name(int p, int q) {
  if (q == 0) return fmt::format("AR({})", p);
  if (p == 0) return fmt::format("MA({})", q);
  return fmt::format("ARMA({},{})", p, q);
}

DriftModel paper_model() {
  DriftModel m;
  m.p = 2;
  m.q = 1;
  m.ar.assign(rig::paper::kAr.begin(), rig::paper::kAr.end());
  m.ma.assign(rig::paper::kMa.begin(), rig::paper::kMa.end());
  m.sigma2 = kPaperSigma2;
  m.bias = kPaperBias;
  m.rate_hz = 100.0;
  m.name = model_name(2, 1);
  return m;
}

DriftModel parse_model(std::string_view toml_text, const std::string& source) {
  toml::table root;
  try {
    root = toml::parse(toml_text, source);
  } catch (const toml::parse_error& e) {
    const auto line = e.source().begin.line;
    throw InputError(source, line == 0 ? std::nullopt : std::optional<std::size_t>(line), "",
                     fmt::format("TOML syntax: {}", rig::escape_bytes(e.description())));
  }
  const Reader r(source);
  r.only_keys(root, "", {"format", "name", "rate_hz", "arma", "trend", "source", "fit"});
  DriftModel m;
  const std::string format = r.string(root, "", "format", true);
  if (format != kModelFormat)
    r.fail(root.get("format"), "format", fmt::format("unsupported model format '{}' (expected '{}')", format, kModelFormat));
  m.name = r.string(root, "", "name", false);
  m.rate_hz = r.number(root, "", "rate_hz");
  if (!(m.rate_hz > 0.0)) r.fail(root.get("rate_hz"), "rate_hz", fmt::format("must be positive, got {}", m.rate_hz));

  const toml::table& arma = *r.table(root, "arma", true);
  r.only_keys(arma, "arma.", {"p", "q", "ar", "ma", "sigma2"});
  const auto p = r.integer(arma, "arma.", "p");
  const auto q = r.integer(arma, "arma.", "q");
  if (p < 0 || p > 16) r.fail(arma.get("p"), "arma.p", fmt::format("must be in 0..16, got {}", p));
  if (q < 0 || q > 16) r.fail(arma.get("q"), "arma.q", fmt::format("must be in 0..16, got {}", q));
  m.p = static_cast<int>(p);
  m.q = static_cast<int>(q);
  m.ar = r.numbers(arma, "arma.", "ar");
  m.ma = r.numbers(arma, "arma.", "ma");
  if (m.ar.size() != static_cast<std::size_t>(m.p))
    r.fail(arma.get("ar"), "arma.ar", fmt::format("has {} coefficients but p = {}", m.ar.size(), m.p));
  if (m.ma.size() != static_cast<std::size_t>(m.q))
    r.fail(arma.get("ma"), "arma.ma", fmt::format("has {} coefficients but q = {}", m.ma.size(), m.q));
  m.sigma2 = r.number(arma, "arma.", "sigma2");
  if (!(m.sigma2 > 0.0)) r.fail(arma.get("sigma2"), "arma.sigma2", fmt::format("must be positive, got {}", m.sigma2));
  if (m.name.empty()) m.name = model_name(m.p, m.q);

  if (const toml::table* trend = r.table(root, "trend", false)) {
    r.only_keys(*trend, "trend.", {"bias", "linear_per_s", "quadratic_per_s2"});
    m.bias = r.optional_number(*trend, "trend.", "bias").value_or(0.0);
    m.trend_per_s = r.optional_number(*trend, "trend.", "linear_per_s").value_or(0.0);
    m.trend2_per_s2 = r.optional_number(*trend, "trend.", "quadratic_per_s2").value_or(0.0);
  }
  if (const toml::table* src = r.table(root, "source", false)) {
    r.only_keys(*src, "source.", {"path", "sha256"});
    m.source_path = r.string(*src, "source.", "path", true);
    m.source_sha256 = r.string(*src, "source.", "sha256", false);
    const bool hex = m.source_sha256.size() == 64 &&
                     m.source_sha256.find_first_not_of("0123456789abcdef") == std::string::npos;
    if (!m.source_sha256.empty() && !hex)
      r.fail(src->get("sha256"), "source.sha256", "must be 64 lower-case hex digits");
  }
  if (const toml::table* fit = r.table(root, "fit", false)) {
    r.only_keys(*fit, "fit.", {"method", "loglik", "aic", "bic", "residual_variance", "converged", "detrend_degree"});
    ModelFitInfo info;
    info.method = r.string(*fit, "fit.", "method", true);
    info.loglik = r.number(*fit, "fit.", "loglik");
    info.aic = r.optional_number(*fit, "fit.", "aic");
    info.bic = r.optional_number(*fit, "fit.", "bic");
    info.residual_variance = r.optional_number(*fit, "fit.", "residual_variance");
    if (const toml::node* c = fit->get("converged")) {
      if (!c->as_boolean()) r.fail(c, "fit.converged", "must be true or false");
      info.converged = c->as_boolean()->get();
    }
    if (fit->get("detrend_degree")) {
      const auto d = r.integer(*fit, "fit.", "detrend_degree");
      if (d < 0 || d > 2) r.fail(fit->get("detrend_degree"), "fit.detrend_degree", fmt::format("must be 0, 1 or 2, got {}", d));
      info.detrend_degree = static_cast<int>(d);
    }
    m.fit = info;
  }
  return m;
}

DriftModel read_model_file(const std::string& path) {
  rig::check_input_file(path, rig::kMaxTextFileBytes, "model file");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path, "cannot open model file");
  std::ostringstream text;
  text << in.rdbuf();
  return parse_model(text.str(), path);
}

std::string format_model(const DriftModel& m) {
  auto array_of = [](const std::vector<double>& v) {
    toml::array a;
    for (double x : v) a.push_back(x);
    return a;
  };
  toml::table root;
  root.insert("format", kModelFormat);
  root.insert("name", m.name.empty() ? model_name(m.p, m.q) : m.name);
  root.insert("rate_hz", m.rate_hz);
  toml::table arma;
  arma.insert("p", static_cast<std::int64_t>(m.p));
  arma.insert("q", static_cast<std::int64_t>(m.q));
  arma.insert("ar", array_of(m.ar));
  arma.insert("ma", array_of(m.ma));
  arma.insert("sigma2", m.sigma2);
  root.insert("arma", std::move(arma));
  toml::table trend;
  trend.insert("bias", m.bias);
  trend.insert("linear_per_s", m.trend_per_s);
  trend.insert("quadratic_per_s2", m.trend2_per_s2);
  root.insert("trend", std::move(trend));
  if (!m.source_path.empty()) {
    toml::table src;
    src.insert("path", m.source_path);
    if (!m.source_sha256.empty()) src.insert("sha256", m.source_sha256);
    root.insert("source", std::move(src));
  }
  if (m.fit) {
    toml::table fit;
    fit.insert("method", m.fit->method);
    fit.insert("loglik", m.fit->loglik);
    if (m.fit->aic) fit.insert("aic", *m.fit->aic);
    if (m.fit->bic) fit.insert("bic", *m.fit->bic);
    if (m.fit->residual_variance) fit.insert("residual_variance", *m.fit->residual_variance);
    if (m.fit->converged) fit.insert("converged", *m.fit->converged);
    if (m.fit->detrend_degree) fit.insert("detrend_degree", static_cast<std::int64_t>(*m.fit->detrend_degree));
    root.insert("fit", std::move(fit));
  }
  std::ostringstream out;
  out << "# rig drift model (docs/analysis.md)\n" << root << "\n";
  return out.str();
}

void write_model_file(const std::string& path, const DriftModel& model) {
  rig::write_output_file("model file", path, format_model(model));  // temp file + rename: never half written
}

}  // namespace rig::analysis
