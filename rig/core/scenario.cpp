// Strict TOML scenario loader. Every table lists the keys it accepts; anything else is an error
// with its line, so a typo in a limit can never silently disable a criterion.
#include "rig/core/scenario.hpp"
#include "rig/core/toml_names.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <fstream>
#include <random>
#include <regex>
#include <limits>
#include <set>
#include <sstream>

#include <fmt/format.h>
#include <toml++/toml.h>

#include "rig/analysis/detrend.hpp"
#include "rig/analysis/record_io.hpp"
#include "rig/db/results_db.hpp"
#include "rig/support/checked_number.hpp"
#include "rig/support/errors.hpp"
#include "rig/support/input_limits.hpp"
#include "rig/support/sha256.hpp"
#include "rig/support/text.hpp"

namespace rig::core {
namespace {

namespace fs = std::filesystem;

// Reads keys of one TOML table, checking types; remembers which keys were consumed so the rest
// can be reported as unknown.
class TableReader {
 public:
  TableReader(const toml::table& table, std::string path, const fs::path& file)
      : table_(table), path_(std::move(path)), file_(file) {}

  [[noreturn]] void fail(const toml::node* node, const std::string& key, const std::string& why) const {
    std::optional<std::size_t> line;
    if (node) line = line_of(*node);
    else if (table_.source().begin.line) line = table_.source().begin.line;
    throw InputError(file_.string(), line, qualified(key), why);
  }

  std::string qualified(const std::string& key) const { return path_.empty() ? key : path_ + "." + key; }

  const toml::node* find(const std::string& key) {
    seen_.insert(key);
    return table_.get(key);
  }

  std::optional<std::string> string(const std::string& key) {
    const toml::node* n = find(key);
    if (!n) return std::nullopt;
    if (!n->is_string()) fail(n, key, fmt::format("expected a string, got {}", toml_type_name(*n)));
    return n->as_string()->get();
  }
  std::optional<double> number(const std::string& key) {
    const toml::node* n = find(key);
    if (!n) return std::nullopt;
    if (n->is_integer()) return static_cast<double>(n->as_integer()->get());
    if (!n->is_floating_point()) fail(n, key, fmt::format("expected a number, got {}", toml_type_name(*n)));
    double v = n->as_floating_point()->get();
    if (!std::isfinite(v)) fail(n, key, "expected a finite number");
    return v;
  }
  std::optional<std::int64_t> integer(const std::string& key) {
    const toml::node* n = find(key);
    if (!n) return std::nullopt;
    if (!n->is_integer()) fail(n, key, fmt::format("expected an integer, got {}", toml_type_name(*n)));
    return n->as_integer()->get();
  }
  std::optional<bool> boolean(const std::string& key) {
    const toml::node* n = find(key);
    if (!n) return std::nullopt;
    if (!n->is_boolean()) fail(n, key, fmt::format("expected true or false, got {}", toml_type_name(*n)));
    return n->as_boolean()->get();
  }
  const toml::table* table(const std::string& key) {
    const toml::node* n = find(key);
    if (!n) return nullptr;
    if (!n->is_table()) fail(n, key, fmt::format("expected a table, got {}", toml_type_name(*n)));
    return n->as_table();
  }
  const toml::array* array(const std::string& key) {
    const toml::node* n = find(key);
    if (!n) return nullptr;
    if (!n->is_array()) fail(n, key, fmt::format("expected an array, got {}", toml_type_name(*n)));
    return n->as_array();
  }

  double positive(const std::string& key, double fallback) {
    auto v = number(key);
    if (!v) return fallback;
    if (!(*v > 0)) fail(find(key), key, fmt::format("must be > 0, got {}", *v));
    return *v;
  }
  double non_negative(const std::string& key, double fallback) {
    auto v = number(key);
    if (!v) return fallback;
    if (*v < 0) fail(find(key), key, fmt::format("must be >= 0, got {}", *v));
    return *v;
  }
  double probability(const std::string& key) {
    auto v = number(key);
    if (!v) return 0.0;
    if (*v < 0 || *v > 1) fail(find(key), key, fmt::format("must be a probability in [0, 1], got {}", *v));
    return *v;
  }
  // An integer key checked for the type and range it ends up in (nothing wraps: 4294967297 is not
  // 1 for an int); `fallback` when absent.
  template <std::integral T>
  T integer_in(const std::string& key, T fallback, T lo, T hi) {
    auto v = integer(key);
    if (!v) return fallback;
    return rig::checked_integer<T>(*v, {file_.string(), line_of(*find(key)), qualified(key)}, lo, hi);
  }
  // A number key that must be finite and > 0, at most `hi`.
  double positive_at_most(const std::string& key, double fallback, double hi) {
    auto v = number(key);
    if (!v) return fallback;
    if (!(*v > 0) || *v > hi) fail(find(key), key, fmt::format("must be > 0 and <= {:g}, got {}", hi, *v));
    return *v;
  }
  std::int64_t integer_at_least(const std::string& key, std::int64_t fallback, std::int64_t min) {
    auto v = integer(key);
    if (!v) return fallback;
    if (*v < min) fail(find(key), key, fmt::format("must be >= {}, got {}", min, *v));
    return *v;
  }
  std::string one_of(const std::string& key, const std::string& fallback, std::initializer_list<const char*> allowed) {
    auto v = string(key);
    if (!v) return fallback;
    for (const char* a : allowed)
      if (*v == a) return *v;
    std::string list;
    for (const char* a : allowed) list += (list.empty() ? "" : ", ") + std::string("\"") + a + "\"";
    fail(find(key), key, fmt::format("expected one of {}, got \"{}\"", list, *v));
  }
  std::string required_string(const std::string& key) {
    auto v = string(key);
    if (!v || v->empty()) fail(nullptr, key, "required string is missing");
    return *v;
  }

  // Every key not read by now is unknown.
  void reject_unknown() const {
    for (const auto& [k, node] : table_) {
      std::string key(k.str());
      if (!seen_.count(key)) fail(&node, key, "unknown key");
    }
  }

 private:
  const toml::table& table_;
  std::string path_;
  fs::path file_;
  std::set<std::string> seen_;
};

fs::path resolve_path(const std::string& value, const fs::path& scenario_file, const fs::path& shared_dir) {
  static const std::string kShared = "$SHARED/";
  if (value.rfind(kShared, 0) == 0) {
    fs::path base = shared_dir.empty() ? fs::path("../shared") : shared_dir;
    return base / value.substr(kShared.size());
  }
  fs::path p(value);
  if (p.is_absolute()) return p;
  return scenario_file.parent_path() / p;
}

// ---- ranges, paths and caps (docs/scenarios.md "Limits") ----
// Each numeric key is checked for the type it ends up in and for what the link can use, so that
// the session's derived figures (3 x timeout_ms, run_timeout_s x 1000, 2 x stall_ms) stay in an int.
constexpr double kMaxRateHz = 1e6;
constexpr int kMaxLinkMs = 600'000;          // timeout_ms, delay_ms, stall_ms: 10 min
constexpr int kMaxRunTimeoutS = 2'000'000;   // 23 days
constexpr int kMinBaud = 50, kMaxBaud = 12'000'000;  // as drivers/open_transport.cpp accepts

void read_link_numbers(TableReader& r, LinkSpec& l) {
  l.baud = r.integer_in<int>("baud", 0, 0, kMaxBaud);
  if (l.baud != 0 && l.baud < kMinBaud)
    r.fail(r.find("baud"), "baud", fmt::format("must be 0 (unpaced) or {} to {}, got {}", kMinBaud, kMaxBaud, l.baud));
  l.batch = r.integer_in<int>("batch", 128, 1, static_cast<int>(drivers::kMaxBatchSamples));         // samples per SAMPLES frame
  l.window = r.integer_in<int>("window", 8, 1, static_cast<int>(drivers::kReplyCacheDepth));         // frames in flight: the board's reply cache
  l.timeout_ms = r.integer_in<int>("timeout_ms", 1000, 1, kMaxLinkMs);
  l.run_timeout_s = r.integer_in<int>("run_timeout_s", 0, 0, kMaxRunTimeoutS);
}

// A file the scenario names must exist, be a readable regular file and be within its size cap,
// or `rig scenario check` fails at the key's line. The message names the path, never the content.
void check_input_path(TableReader& r, const std::string& key, const std::string& resolved, std::uint64_t max_bytes,
                      const std::string& what) {
  try {
    rig::check_input_file(resolved, max_bytes, what);
  } catch (const InputError& e) {
    r.fail(r.find(key), key, fmt::format("{}: {}", resolved, e.reason()));
  }
}

// The replay record exists and is within the record caps; for a raw record also its sample
// count against offset + samples (a CSV's rows are counted when it is read).
void check_replay_file(TableReader& r, const SourceSpec& s) {
  check_input_path(r, "file", s.file.string(), rig::kMaxRecordFileBytes, "record file");
  const std::size_t width = rig::analysis::raw_sample_bytes(rig::analysis::parse_record_format(s.format, "source.format"));
  if (width == 0) return;  // CSV
  std::error_code ec;
  const auto bytes = fs::file_size(s.file, ec);
  if (ec) return;
  const std::size_t n = static_cast<std::size_t>(bytes / width);
  if (s.offset >= n)
    r.fail(r.find("offset"), "offset", fmt::format("{} is beyond the record's {} samples", s.offset, n));
}

// A unit is written into reports, CSV headers and the database: short, printable, no spaces.
std::string read_unit(TableReader& r) {
  auto u = r.string("unit");
  if (!u) return kDefaultSignalUnit;
  if (u->empty() || u->size() > 24) r.fail(r.find("unit"), "unit", "expected a unit of 1 to 24 characters, e.g. \"deg/s\"");
  for (char c : *u)
    if (!(std::isalnum(static_cast<unsigned char>(c)) || std::string_view("/*^()._-").find(c) != std::string_view::npos))
      r.fail(r.find("unit"), "unit",
             fmt::format("\"{}\": a unit may hold letters, digits and / * ^ ( ) . _ - only (e.g. \"deg/s\", \"mV\")", *u));
  return *u;
}

SourceSpec read_source(TableReader& r, const fs::path& file, const fs::path& shared_dir, RecordCheck record) {
  SourceSpec s;
  s.unit = read_unit(r);
  std::string kind = r.one_of("kind", "", {"synth", "replay"});
  if (kind.empty()) r.fail(nullptr, "kind", "required: \"synth\" or \"replay\"");
  s.kind = kind == "synth" ? SourceSpec::Kind::Synth : SourceSpec::Kind::Replay;
  if (s.kind == SourceSpec::Kind::Synth) {
    auto model = r.string("model");
    s.model = model.value_or("paper");
    if (s.model != "paper") {
      s.model = resolve_path(s.model, file, shared_dir).string();
      check_input_path(r, "model", s.model, rig::kMaxTextFileBytes, "model file");
    }
    // No seed: a fresh one every run (draw_exam); a fixed one reproduces the same samples.
    if (auto seed = r.integer("seed")) {
      if (*seed < 0) r.fail(r.find("seed"), "seed", "must be >= 0");
      s.seed = static_cast<std::uint64_t>(*seed);
      s.seed_rule = SourceSpec::SeedRule::fixed;
    } else {
      s.seed_rule = SourceSpec::SeedRule::per_run;
    }
    if (!r.integer("samples")) r.fail(nullptr, "samples", "required for a synthesized source");
    s.samples = r.integer_in<std::size_t>("samples", 0, 100, rig::kMaxRunSamples);
    s.rate_hz = r.positive_at_most("rate_hz", 100.0, kMaxRateHz);
    s.bias = r.number("bias").value_or(0.0);
    s.trend = r.number("trend").value_or(0.0);
    s.trend2 = r.number("trend2").value_or(0.0);
    s.noise = r.non_negative("noise", 0.0);
  } else {
    s.file = resolve_path(r.required_string("file"), file, shared_dir);
    s.format = r.one_of("format", "csv", {"csv", "f32", "f64"});
    if (const toml::node* n = r.find("column")) {
      if (n->is_integer()) s.column = std::to_string(r.integer_in<std::uint32_t>("column", 0, 0, 0xFFFFFFFEu));
      else if (n->is_string()) s.column = n->as_string()->get();
      else r.fail(n, "column", "expected a column index or header name");
      rig::check_column_text(s.column, {file.string(), line_of(*n), r.qualified("column")});
    }
    const bool rate = r.number("rate_hz").has_value();
    s.rate_hz = r.positive_at_most("rate_hz", 0.0, kMaxRateHz);  // 0: from the record's time column
    if (s.format != "csv" && !rate) r.fail(nullptr, "rate_hz", "required for raw f32/f64 records");
    s.samples = r.integer_in<std::size_t>("samples", 0, 0, rig::kMaxRunSamples);
    s.offset = r.integer_in<std::size_t>("offset", 0, 0, rig::kMaxRecordSamples);
    if (record == RecordCheck::at_load) check_replay_file(r, s);
  }
  r.reject_unknown();
  return s;
}

SignalSpec read_signal(TableReader& r) {
  SignalSpec s;
  std::string kind = r.one_of("kind", "", {"step", "ramp", "sine"});
  if (kind.empty()) r.fail(nullptr, "kind", "required: \"step\", \"ramp\" or \"sine\"");
  s.kind = kind == "step" ? SignalSpec::Kind::Step : kind == "ramp" ? SignalSpec::Kind::Ramp : SignalSpec::Kind::Sine;
  s.start_s = r.non_negative("start_s", 0.0);
  auto amp = r.number("amplitude");
  if (!amp || *amp == 0.0) r.fail(amp ? r.find("amplitude") : nullptr, "amplitude", "required, non-zero");
  s.amplitude = *amp;
  s.duration_s = r.non_negative("duration_s", 0.0);
  if (s.kind == SignalSpec::Kind::Ramp && s.duration_s <= 0) r.fail(nullptr, "duration_s", "a ramp needs duration_s > 0");
  if (s.kind == SignalSpec::Kind::Sine) {
    auto f = r.number("frequency_hz");
    if (!f || !(*f > 0)) r.fail(f ? r.find("frequency_hz") : nullptr, "frequency_hz", "a sine needs frequency_hz > 0");
    s.frequency_hz = *f;
  }
  r.reject_unknown();
  return s;
}

// ---- the fitted model's order and its fallback; the calibration's trend; what criteria need ----

// "ARMA(p,q)", "AR(p)" or "MA(q)" within the fitter's orders (p <= 4, q <= 2, p + q >= 1).
std::optional<rig::analysis::ArmaOrder> parse_fit_order(const std::string& text) {
  static const std::regex arma(R"(ARMA\((\d),(\d)\))"), ar(R"(AR\((\d)\))"), ma(R"(MA\((\d)\))");
  std::smatch m;
  rig::analysis::ArmaOrder o;
  if (std::regex_match(text, m, arma)) o = {std::stoi(m[1]), std::stoi(m[2])};
  else if (std::regex_match(text, m, ar)) o = {std::stoi(m[1]), 0};
  else if (std::regex_match(text, m, ma)) o = {0, std::stoi(m[1])};
  else return std::nullopt;
  if (o.p > rig::analysis::kMaxArOrder || o.q > rig::analysis::kMaxMaOrder || o.p + o.q < 1) return std::nullopt;
  return o;
}

std::string fit_order_expected() {
  return fmt::format("an order like \"ARMA(2,1)\", \"AR(2)\" or \"MA(1)\" with p <= {}, q <= {}, p + q >= 1",
                     rig::analysis::kMaxArOrder, rig::analysis::kMaxMaOrder);
}

// [filter] fit (validated here, at load), fit_fallback and fit_candidates. Called by read_filter
// once `model` is known.
void read_fit_choice(TableReader& r, FilterSpec& f) {
  auto order = parse_fit_order(f.fit);
  if (!order) r.fail(r.find("fit"), "fit", fmt::format("expected {}, got \"{}\"", fit_order_expected(), f.fit));
  f.fit_order = *order;
  f.fit_fallback = r.one_of("fit_fallback", "error", {"error", "bic", "paper_rule"});
  if (r.find("fit_fallback") && f.model != "fit")
    r.fail(r.find("fit_fallback"), "fit_fallback",
           fmt::format("only used with model = \"fit\" (model is \"{}\": nothing is fitted)", f.model));
  if (const toml::array* cands = r.array("fit_candidates")) {
    if (f.fit_fallback == "error")
      r.fail(r.find("fit_candidates"), "fit_candidates",
             "only used with fit_fallback = \"bic\" or \"paper_rule\" (with \"error\" no other order is fitted)");
    for (const auto& c : *cands) {
      auto o = c.is_string() ? parse_fit_order(c.as_string()->get()) : std::nullopt;
      if (!o) r.fail(&c, "fit_candidates", fmt::format("expected an array of orders: each {}", fit_order_expected()));
      const std::string name = c.as_string()->get();
      if (std::find(f.fit_candidates.begin(), f.fit_candidates.end(), name) != f.fit_candidates.end())
        r.fail(&c, "fit_candidates", fmt::format("\"{}\" is listed twice", name));
      f.fit_candidates.push_back(name);
      f.fit_candidate_orders.push_back(*o);
    }
    if (f.fit_candidates.empty()) r.fail(r.find("fit_candidates"), "fit_candidates", "must name at least one order");
  } else if (f.fit_fallback != "error") {
    for (const auto& o : rig::analysis::paper_model_orders()) {
      f.fit_candidate_orders.push_back(o);
      f.fit_candidates.push_back(arma_order_name(o));
    }
  }
}

// [calibration] trend_degree: 0, 1 or 2; absent, the paper's F-test picks it.
std::optional<int> read_trend_degree(TableReader& r) {
  if (!r.find("trend_degree")) return std::nullopt;
  const auto d = r.integer_at_least("trend_degree", 0, 0);
  if (d > rig::analysis::kMaxTrendDegree)
    r.fail(r.find("trend_degree"), "trend_degree",
           fmt::format("must be 0 (the mean), 1 or 2, got {} (absent: the F-test picks it)", d));
  return static_cast<int>(d);
}

// A criterion on a metric the scenario cannot produce would only ever fail: the registry says what
// each metric needs (Needs: the truth) and its group (dynamics: measured on the [dynamics] test
// signal), and a scenario without it is refused here, naming the key.
void check_criteria_needs(const Scenario& s) {
  const bool replay = s.source.kind == SourceSpec::Kind::Replay;
  const bool dynamics_test = s.dynamics.has_value();
  for (const auto& c : s.acceptance) {
    const MetricDef* m = find_metric(c.metric);
    if (!m) continue;
    const std::string key = "acceptance." + c.keys.front();
    if (m->needs == Needs::truth && replay)
      throw InputError(s.file.string(), static_cast<std::size_t>(c.line), key,
                       fmt::format("{} needs {}: a replayed record has no truth to compare with. On a real record "
                                   "judge the scored segment against the calibration's estimate instead "
                                   "(mean_shift_max, mean_shift_sigma_max, variance_reduction_min)",
                                   c.metric, to_string(m->needs)));
    if (m->group == MetricGroup::dynamics && m->segment != Segment::design && !dynamics_test)
      throw InputError(s.file.string(), static_cast<std::size_t>(c.line), key,
                       fmt::format("{} is measured on the [dynamics] test signal and the scenario states none: it "
                                   "could never be measured (add a [dynamics] table, docs/scenarios.md)",
                                   c.metric));
  }
}

// Rate fidelity (metric_registry.hpp, RateFidelityRule): a criterion a filter that blocks the rate
// passes too needs its companions, the DC gain (and, with a test signal, the bandwidth) bounded
// from below, or a stated waiver. `waiver`: the reason and its line, when the scenario gives one.
void check_rate_fidelity(Scenario& s, const std::optional<std::string>& waiver, int waiver_line) {
  const RateFidelityRule& rule = rate_fidelity_rule();
  const bool dynamics_test = s.dynamics.has_value();
  const Criterion* guarded = nullptr;  // the first the file states (acceptance is in line order)
  for (const auto& c : s.acceptance)
    if (!guarded && std::find(rule.guarded.begin(), rule.guarded.end(), c.metric) != rule.guarded.end()) guarded = &c;
  std::vector<std::string> missing;
  for (const auto& comp : rule.companions) {
    if (comp.with_dynamics != dynamics_test) continue;
    const auto ref = find_acceptance_key(comp.key);
    bool stated = false;
    for (const auto& c : s.acceptance) {
      if (std::find(c.keys.begin(), c.keys.end(), std::string(comp.key)) == c.keys.end()) continue;
      if (guarded && !(c.lower > 0))
        throw InputError(s.file.string(), static_cast<std::size_t>(c.line), "acceptance." + std::string(comp.key),
                         fmt::format("a lower limit of {} bounds nothing: state the least {} the scenario accepts "
                                     "(rate fidelity, docs/scenarios.md)",
                                     c.lower, ref ? std::string(ref->metric->name) : std::string(comp.key)));
      stated = true;
    }
    if (!stated) missing.push_back(fmt::format("{} ({})", comp.key, comp.what));
  }
  const std::string waiver_key = "acceptance." + std::string(rule.waiver_key);
  if (waiver) {
    std::string reason = *waiver;
    reason.erase(0, reason.find_first_not_of(" \t"));
    if (reason.empty())
      throw InputError(s.file.string(), static_cast<std::size_t>(waiver_line), waiver_key,
                       "expected the reason the scenario does not judge rate fidelity, got an empty string");
    if (!guarded || missing.empty())
      throw InputError(s.file.string(), static_cast<std::size_t>(waiver_line), waiver_key,
                       !guarded ? "nothing to waive: the scenario states no noise criterion that needs a rate bound"
                                : "nothing to waive: the scenario already bounds the rate (remove the waiver)");
    s.rate_fidelity_waiver = *waiver;
    std::string without;
    for (const auto& m : missing) without += (without.empty() ? "" : ", ") + m.substr(0, m.find(' '));
    s.notes.push_back(fmt::format("{}:{}: {}: rate fidelity not judged (acceptance.{} without {}): {}", s.file.string(),
                                  waiver_line, waiver_key, guarded->keys.front(), without, *waiver));
    return;
  }
  if (!guarded || missing.empty()) return;
  std::string need;
  for (std::size_t i = 0; i < missing.size(); ++i) need += (i ? " and " : "") + missing[i];
  throw InputError(s.file.string(), static_cast<std::size_t>(guarded->line), "acceptance." + guarded->keys.front(),
                   fmt::format("{} is passed as well by a filter that blocks the rate (a DC gain of 0.01 lowers the "
                               "variance and keeps the mean): the scenario {} [dynamics] test signal, so it must also "
                               "state {}; or give the reason it does not judge rate fidelity, {} = \"...\" "
                               "(docs/scenarios.md \"Rate fidelity\")",
                               guarded->metric, dynamics_test ? "has a" : "has no", need, rule.waiver_key));
}

FilterSpec read_filter(TableReader& r, const fs::path& file, const fs::path& shared_dir) {
  FilterSpec f;
  const auto form_name = r.string("form");
  if (!form_name) r.fail(nullptr, "form", "required: " + drivers::filter_form_names());
  const auto form = drivers::filter_form_from_name(*form_name);
  if (!form) r.fail(r.find("form"), "form", fmt::format("expected one of {}, got \"{}\"", drivers::filter_form_names(), *form_name));
  f.form = *form;
  f.model = r.string("model").value_or("fit");
  if (f.model != "fit" && f.model != "paper") {
    f.model = resolve_path(f.model, file, shared_dir).string();
    check_input_path(r, "model", f.model, rig::kMaxTextFileBytes, "model file");
  }
  f.fit = r.string("fit").value_or("ARMA(2,1)");
  // Q
  if (const toml::node* n = r.find("q")) {
    if (n->is_string()) {
      if (n->as_string()->get() != "model") r.fail(n, "q", "expected \"model\" or a number > 0");
      f.q_rule = "model";
    } else {
      auto v = r.number("q");
      if (!(*v > 0)) r.fail(n, "q", fmt::format("must be > 0, got {}", *v));
      f.q_rule = "value";
      f.q_value = *v;
    }
  }
  // R
  auto r_rule = r.string("r_rule");
  auto r_value = r.number("r");
  auto r_over_q = r.number("r_over_q");
  if (r_value && !(*r_value > 0)) r.fail(r.find("r"), "r", fmt::format("must be > 0, got {}", *r_value));
  if (r_over_q && !(*r_over_q > 0)) r.fail(r.find("r_over_q"), "r_over_q", fmt::format("must be > 0, got {}", *r_over_q));
  if (r_rule) {
    if (*r_rule != "ratio" && *r_rule != "value" && *r_rule != "residual")
      r.fail(r.find("r_rule"), "r_rule", fmt::format("expected \"ratio\", \"value\" or \"residual\", got \"{}\"", *r_rule));
    f.r_rule = *r_rule;
  } else {
    f.r_rule = r_value ? "value" : "ratio";
  }
  if (f.r_rule == "value" && !r_value) r.fail(nullptr, "r", "r_rule = \"value\" needs r");
  if (f.r_rule == "ratio" && !r_over_q) r.fail(nullptr, "r_over_q", "R must be stated: give r_over_q, r, or r_rule = \"residual\"");
  if (f.r_rule != "value" && r_value) r.fail(r.find("r"), "r", fmt::format("r is only used with r_rule = \"value\" (rule is \"{}\")", f.r_rule));
  f.r_value = r_value.value_or(0.0);
  f.r_over_q = r_over_q.value_or(0.0);
  f.p0 = r.positive("p0", 1.0);
  read_fit_choice(r, f);
  r.reject_unknown();
  return f;
}

FaultSpec read_faults(TableReader& r) {
  FaultSpec f;
  drivers::DirectionFaults& d = f.line;
  d.corrupt_byte_p = r.probability("corrupt");
  d.drop_byte_p = r.probability("drop_bytes");
  d.drop_frame_p = r.probability("drop_frames");
  d.dup_frame_p = r.probability("duplicate");
  d.delay_ms = r.integer_in<int>("delay_ms", 0, 0, kMaxLinkMs);
  d.stall_at_frame = r.integer_in<long>("stall_at_frame", -1, -1, std::numeric_limits<std::int32_t>::max());
  d.stall_ms = r.integer_in<int>("stall_ms", 0, 0, kMaxLinkMs);
  if (d.stall_at_frame >= 0 && d.stall_ms <= 0) r.fail(nullptr, "stall_ms", "stall_at_frame needs stall_ms > 0");
  auto seed = r.integer("seed");
  if (seed && *seed < 0) r.fail(r.find("seed"), "seed", "must be >= 0");
  f.seed = seed ? static_cast<std::uint64_t>(*seed) : 1;
  r.reject_unknown();
  return f;
}

// [dynamics]: the dynamic test signal (rig/analysis/dynamics.hpp) in physical units. The plan's
// own checks (make_test_signal: allowances shorter than their segments, frequencies below Nyquist)
// need the sample rate and run in the source phase; here: types, signs and what needs what.
DynamicsSpec read_dynamics(TableReader& r) {
  DynamicsSpec d;
  auto start = r.number("start_s");
  if (!start) r.fail(nullptr, "start_s", "required: when the test signal begins (s), after the calibration segment");
  if (*start < 0) r.fail(r.find("start_s"), "start_s", fmt::format("must be >= 0, got {}", *start));
  d.start_s = *start;
  d.line = static_cast<int>(line_of(*r.find("start_s")));
  auto& p = d.plan;
  p.lead_in_s = r.positive("lead_in_s", 1.0);
  auto rate = r.number("constant_rate");
  if (!rate || *rate == 0.0)
    r.fail(rate ? r.find("constant_rate") : nullptr, "constant_rate",
           "required, non-zero: the constant rate the DC gain is measured at (the signal unit)");
  p.constant_rate = *rate;
  p.constant_s = r.positive("constant_s", 5.0);
  p.constant_settle_s = r.non_negative("constant_settle_s", 2.0);
  p.step_s = r.non_negative("step_s", 0.0);
  auto step_rate = r.number("step_rate");
  if (p.step_s > 0 && !step_rate) r.fail(nullptr, "step_rate", "step_s > 0 needs step_rate: the level the step goes to");
  if (p.step_s == 0 && step_rate) r.fail(r.find("step_rate"), "step_rate", "step_rate needs step_s > 0");
  p.step_rate = step_rate.value_or(0.0);
  if (const toml::array* hz = r.array("sine_hz")) {
    for (const auto& f : *hz) {
      if (!f.is_number()) r.fail(&f, "sine_hz", "expected an array of frequencies in Hz");
      const double v = f.is_integer() ? static_cast<double>(f.as_integer()->get()) : f.as_floating_point()->get();
      if (!(v > 0) || !std::isfinite(v)) r.fail(&f, "sine_hz", fmt::format("a frequency must be > 0 Hz, got {}", v));
      if (!p.sine_hz.empty() && !(v > p.sine_hz.back()))
        r.fail(&f, "sine_hz", fmt::format("frequencies must ascend, {} after {}", v, p.sine_hz.back()));
      p.sine_hz.push_back(v);
    }
  }
  auto amplitude = r.number("sine_amplitude");
  if (!p.sine_hz.empty() && !amplitude) r.fail(nullptr, "sine_amplitude", "sine_hz needs sine_amplitude (the signal unit)");
  if (amplitude && !(*amplitude > 0))
    r.fail(r.find("sine_amplitude"), "sine_amplitude", fmt::format("must be > 0, got {}", *amplitude));
  p.sine_amplitude = amplitude.value_or(0.0);
  p.sine_settle_s = r.non_negative("sine_settle_s", 1.0);
  p.sine_periods = r.positive("sine_periods", 4.0);
  p.sine_measure_s = r.non_negative("sine_measure_s", 1.0);
  r.reject_unknown();
  return d;
}

// [link] paced / overrun_deadline_ms: stream at the source's sample rate, counting overruns.
void read_pacing(TableReader& r, LinkSpec& l) {
  l.paced = r.boolean("paced").value_or(false);
  if (r.find("overrun_deadline_ms")) {
    if (!l.paced) r.fail(r.find("overrun_deadline_ms"), "overrun_deadline_ms", "only used with paced = true");
    l.overrun_deadline_ms = r.positive("overrun_deadline_ms", 0.0);
  }
}

LinkSpec read_link(TableReader& r, const fs::path& file) {
  LinkSpec l;
  l.port = r.string("port").value_or("emulator");
  read_link_numbers(r, l);
  if (const toml::array* args = r.array("emulator_args")) {
    for (const auto& a : *args) {
      if (!a.is_string()) r.fail(&a, "emulator_args", "expected an array of strings");
      l.emulator_args.push_back(a.as_string()->get());
    }
  }
  read_pacing(r, l);
  if (const toml::table* t = r.table("faults")) {
    TableReader fr(*t, r.qualified("faults"), file);
    l.faults = read_faults(fr);
  }
  r.reject_unknown();
  return l;
}

CalibrationSpec read_calibration(TableReader& r) {
  CalibrationSpec c;
  c.line = 0;
  c.trend_degree = read_trend_degree(r);
  const char* given = nullptr;
  for (const char* key : {"fraction", "seconds", "samples"}) {
    if (!r.find(key)) continue;
    if (given) r.fail(r.find(key), key, fmt::format("give one of fraction, seconds or samples (also given: {})", given));
    given = key;
  }
  if (!given) {
    r.reject_unknown();
    return c;  // the default: the first 20 %
  }
  c.line = static_cast<int>(line_of(*r.find(given)));
  const std::string key = given;
  if (key == "fraction") {
    c.rule = CalibrationSpec::Rule::Fraction;
    c.value = *r.number(key);
    if (!(c.value > 0 && c.value < 1)) r.fail(r.find(key), key, fmt::format("must be in (0, 1), got {}", c.value));
  } else if (key == "seconds") {
    c.rule = CalibrationSpec::Rule::Seconds;
    c.value = *r.number(key);
    if (!(c.value > 0)) r.fail(r.find(key), key, fmt::format("must be > 0, got {}", c.value));
  } else {
    c.rule = CalibrationSpec::Rule::Samples;
    c.value = static_cast<double>(r.integer_in<std::size_t>(key, 0, 1, rig::kMaxRunSamples));
  }
  r.reject_unknown();
  return c;
}

ScoringSpec read_scoring(TableReader& r) {
  ScoringSpec s;
  if (r.find("settle_s")) s.settle_s = r.non_negative("settle_s", 0.0);
  r.reject_unknown();
  return s;
}

// [acceptance]: every key comes from the metric registry; the keys of one metric make one
// criterion (lower + upper = within), so no limit can replace another.
// "MAJOR.MINOR" (each 0..65535) as HELLO's fw_version word.
std::optional<std::uint32_t> parse_fw_version(const std::string& text) {
  static const std::regex re(R"(([0-9]{1,5})\.([0-9]{1,5}))");
  std::smatch m;
  if (!std::regex_match(text, m, re)) return std::nullopt;
  const unsigned long major = std::stoul(m[1].str()), minor = std::stoul(m[2].str());
  if (major > 0xFFFF || minor > 0xFFFF) return std::nullopt;
  return static_cast<std::uint32_t>(major << 16 | minor);
}

Criterion board_criterion(const char* metric, const char* key, int line, Comparator cmp, double limit) {
  Criterion c;
  c.metric = metric;
  c.comparator = cmp;
  c.lower = c.upper = limit;
  if (cmp == Comparator::at_most) c.lower = 0.0;
  c.keys = {std::string("board.") + key};
  c.line = line;
  return c;
}

// [board] and the criteria it states (before [acceptance]'s, in this order).
BoardSpec read_board(TableReader& r, const fs::path& file, std::vector<Criterion>& criteria) {
  BoardSpec b;
  auto line = [&](const char* key) { return static_cast<int>(line_of(*r.find(key))); };
  if (auto a = r.string("arithmetic")) {
    const auto f = drivers::float_format_from_name(*a);
    if (!f) {
      std::string list;
      for (auto ff : drivers::float_formats()) list += (list.empty() ? "\"" : ", \"") + std::string(drivers::name(ff)) + "\"";
      r.fail(r.find("arithmetic"), "arithmetic", fmt::format("expected one of {}, got \"{}\"", list, *a));
    }
    b.arithmetic = *f;
    criteria.push_back(board_criterion("board_arithmetic_mismatch", "arithmetic", line("arithmetic"), Comparator::equal, 0.0));
  }
  if (r.find("board_id")) {
    b.board_id = r.integer_in<std::uint32_t>("board_id", 0, 0, 0xFFFFFFFFu);  // HELLO board_id is u32
    criteria.push_back(board_criterion("board_id_mismatch", "board_id", line("board_id"), Comparator::equal, 0.0));
  }
  if (auto v = r.string("firmware_min")) {
    const auto w = parse_fw_version(*v);
    if (!w) r.fail(r.find("firmware_min"), "firmware_min", fmt::format("expected \"MAJOR.MINOR\" (each 0..65535), got \"{}\"", *v));
    b.firmware_min = *w;
    b.firmware_min_text = *v;
    criteria.push_back(board_criterion("firmware_below_minimum", "firmware_min", line("firmware_min"), Comparator::equal, 0.0));
  }
  if (r.find("full_scale")) b.full_scale = r.positive_at_most("full_scale", 0.0, 3.4e38);
  b.clock_tolerance = r.positive_at_most("clock_tolerance", 1e-3, 0.5);
  if (r.find("clock_hz")) {
    b.clock_hz = r.positive_at_most("clock_hz", 0.0, 1e12);
    b.clock_source = fmt::format("{}:{}", file.string(), line("clock_hz"));
    criteria.push_back(board_criterion("board_clock_error", "clock_hz", line("clock_hz"), Comparator::at_most, b.clock_tolerance));
  } else if (r.find("clock_tolerance")) {
    r.fail(r.find("clock_tolerance"), "clock_tolerance", "needs clock_hz (the clock it is a tolerance of)");
  }
  r.reject_unknown();
  return b;
}

// [exam] ranges: [lo, hi] with lo <= hi, finite; `log` ranges need lo > 0.
ExamRange read_range(TableReader& r, const std::string& key, bool log) {
  const toml::array* a = r.array(key);
  const auto bad = [&](const toml::node* n) -> ExamRange {
    r.fail(n, key, log ? "expected [lo, hi] with 0 < lo <= hi (drawn log-uniformly)" : "expected [lo, hi] with lo <= hi");
  };
  if (!a || a->size() != 2 || !(*a)[0].is_number() || !(*a)[1].is_number()) return bad(r.find(key));
  auto num = [](const toml::node& n) {
    return n.is_integer() ? static_cast<double>(n.as_integer()->get()) : n.as_floating_point()->get();
  };
  ExamRange out{num((*a)[0]), num((*a)[1]), log};
  if (!std::isfinite(out.lo) || !std::isfinite(out.hi) || out.lo > out.hi || (log && !(out.lo > 0))) return bad(r.find(key));
  return out;
}

ExamSpec read_exam(TableReader& r) {
  ExamSpec e;
  if (const toml::array* forms = r.array("forms")) {
    for (const auto& f : *forms) {
      const auto form = f.is_string() ? drivers::filter_form_from_name(f.as_string()->get()) : std::nullopt;
      if (!form) r.fail(&f, "forms", fmt::format("expected an array of filter forms ({})", drivers::filter_form_names()));
      e.forms.push_back(*form);
    }
    if (e.forms.empty()) r.fail(r.find("forms"), "forms", "states no form");
  }
  if (r.find("r_over_q")) e.r_over_q = read_range(r, "r_over_q", true);
  if (r.find("p0")) e.p0 = read_range(r, "p0", true);
  if (r.find("bias")) e.bias = read_range(r, "bias", false);
  if (r.find("trend")) e.trend = read_range(r, "trend", false);
  if (r.find("trend2")) e.trend2 = read_range(r, "trend2", false);
  r.reject_unknown();
  return e;
}

std::vector<Criterion> read_acceptance(TableReader& ar, std::vector<std::string>& notes, const fs::path& file) {
  std::vector<Criterion> out;
  for (const auto& m : metric_registry()) {
    std::optional<double> lower, upper, equal;
    Criterion c;
    c.metric = std::string(m.name);
    for (const auto& k : m.keys) {
      const std::string key(k.key);
      auto v = ar.number(key);
      if (!v) continue;
      if (m.limit_non_negative && *v < 0) ar.fail(ar.find(key), key, fmt::format("limit must be >= 0, got {}", *v));
      if (c.keys.empty()) c.line = static_cast<int>(line_of(*ar.find(key)));
      c.keys.push_back(key);
      (k.bound == Bound::lower ? lower : k.bound == Bound::upper ? upper : equal) = *v;
    }
    if (c.keys.empty()) continue;
    if (equal && (lower || upper))
      ar.fail(ar.find(c.keys.back()), c.keys.back(),
              fmt::format("{} states an exact value; it cannot be combined with {}", c.keys.front(), c.keys.back()));
    if (equal) {
      c.comparator = Comparator::equal;
      c.lower = c.upper = *equal;
    } else if (lower && upper) {
      if (*lower > *upper)
        ar.fail(ar.find(c.keys.back()), c.keys.back(),
                fmt::format("the upper limit {} is below the lower limit {} ({})", *upper, *lower, c.keys.front()));
      c.comparator = Comparator::within;
      c.lower = *lower;
      c.upper = *upper;
    } else if (lower) {
      c.comparator = Comparator::at_least;
      c.lower = *lower;
    } else {
      c.comparator = Comparator::at_most;
      c.upper = *upper;
    }
    out.push_back(std::move(c));
  }
  // In the order the file states them (the first key of a two-sided pair).
  std::stable_sort(out.begin(), out.end(), [](const Criterion& a, const Criterion& b) { return a.line < b.line; });
  for (const auto& retired : retired_acceptance_keys()) {
    const std::string key(retired.key);
    if (const toml::node* n = ar.find(key)) {
      if (!retired.still_loads) ar.fail(n, key, std::string(retired.note));
      if (!n->is_integer() && !n->is_floating_point()) ar.fail(n, key, "expected a number");
      notes.push_back(fmt::format("{}:{}: acceptance.{}: {}", file.string(), line_of(*n), key, retired.note));
    }
  }
  return out;
}

}  // namespace

std::string arma_order_name(rig::analysis::ArmaOrder o) {
  if (o.q == 0) return fmt::format("AR({})", o.p);
  if (o.p == 0) return fmt::format("MA({})", o.q);
  return fmt::format("ARMA({},{})", o.p, o.q);
}

std::string limit_text(const Criterion& c) {
  const bool has_lower = c.comparator != Comparator::at_most, has_upper = c.comparator != Comparator::at_least;
  return rig::db::format_limits(std::string(to_string(c.comparator)), has_lower ? std::optional(c.lower) : std::nullopt,
                                has_upper ? std::optional(c.upper) : std::nullopt);
}

namespace {
// A TOML basic string: quotes, backslashes and control characters escaped, so the comment block
// stays one line per key whatever the path holds.
std::string toml_quoted(const std::string& v) {
  std::string o = "\"";
  for (char c : v) {
    const auto u = static_cast<unsigned char>(c);
    if (c == '"' || c == '\\') o += '\\', o += c;
    else if (u < 0x20 || u == 0x7f) o += fmt::format("\\u{:04X}", u);
    else o += c;
  }
  return o + "\"";
}
}  // namespace

void apply_replay_override(Scenario& s, const ReplayOverride& o) {
  if (o.empty()) return;
  auto refuse = [&](const char* flag, const std::string& why) {
    throw InputError(s.file.string(), std::nullopt, flag, why);
  };
  const char* first = o.record ? "--record" : o.column ? "--column" : o.rate_hz ? "--rate" : "--samples";
  if (s.source.kind != SourceSpec::Kind::Replay)
    refuse(first, fmt::format("scenario \"{}\" synthesizes its source ([source] kind = \"synth\"): --record, --column, "
                              "--rate and --samples replace a replay scenario's record only",
                              s.name));
  std::string block = "\n# ---- rig run: command-line overrides of [source] (the run used these) ----\n";
  if (o.record) {
    if (o.record->empty()) refuse("--record", "expected a record file");
    s.source.file = fs::absolute(*o.record).lexically_normal();  // relative to the current directory
    block += fmt::format("# file = {}  # --record\n", toml_quoted(s.source.file.string()));
  }
  if (o.column) {
    if (o.column->empty()) refuse("--column", "expected a column index or header name");
    s.source.column = *o.column;
    block += fmt::format("# column = {}  # --column\n", toml_quoted(*o.column));
  }
  if (o.rate_hz) {
    if (!(*o.rate_hz > 0) || !std::isfinite(*o.rate_hz)) refuse("--rate", fmt::format("must be > 0 Hz, got {}", *o.rate_hz));
    s.source.rate_hz = *o.rate_hz;
    block += fmt::format("# rate_hz = {}  # --rate\n", *o.rate_hz);
  }
  if (o.samples) {
    if (*o.samples < 1) refuse("--samples", "must be >= 1");
    s.source.samples = *o.samples;
    block += fmt::format("# samples = {}  # --samples\n", *o.samples);
  }
  if (!s.content.empty() && s.content.back() != '\n') s.content += '\n';
  s.content += block;
  s.sha256 = sha256_hex(s.content);
}

namespace {
// splitmix64 (Steele, Lea, Flood 2014): the exam's own generator, fully specified, so a seed
// draws the same exam on every platform (std::uniform_real_distribution is not specified).
struct ExamGenerator {
  std::uint64_t state;
  std::uint64_t next() {
    std::uint64_t z = (state += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  double unit() { return static_cast<double>(next() >> 11) * 0x1.0p-53; }  // [0, 1)
  double in(const ExamRange& r) {
    const double u = unit();
    return r.log ? std::exp(std::log(r.lo) + u * (std::log(r.hi) - std::log(r.lo))) : r.lo + u * (r.hi - r.lo);
  }
};
// Shortest text that reads back as the same double.
std::string exact(double v) { return fmt::format("{}", v); }
}  // namespace

void draw_exam(Scenario& s, std::optional<std::uint64_t> seed_override) {
  ExamDraw d;
  if (seed_override) {
    d.seed = *seed_override;
    d.seed_source = "--seed";
  } else if (s.source.kind == SourceSpec::Kind::Synth && s.source.seed_rule == SourceSpec::SeedRule::fixed) {
    d.seed = s.source.seed;
    d.seed_source = "scenario";
  } else {
    std::random_device rd;
    do d.seed = ((static_cast<std::uint64_t>(rd()) << 32) | rd()) & ((1ull << 53) - 1); while (d.seed == 0);
    d.seed_source = "drawn";
  }
  s.source.seed = d.seed;
  if (s.exam) {
    const ExamSpec& e = *s.exam;
    ExamGenerator g{d.seed ^ 0x6578616D2D726967ull};  // "exam-rig": not the synthesis's stream
    if (!e.forms.empty()) {
      s.filter.form = e.forms[g.next() % e.forms.size()];
      d.values.emplace_back("filter.form", toml_quoted(std::string(drivers::name(s.filter.form))));
    }
    auto draw = [&](const std::optional<ExamRange>& r, double& target, const char* key) {
      if (!r) return;
      target = g.in(*r);
      d.values.emplace_back(key, exact(target));
    };
    draw(e.r_over_q, s.filter.r_over_q, "filter.r_over_q");
    draw(e.p0, s.filter.p0, "filter.p0");
    draw(e.bias, s.source.bias, "source.bias");
    draw(e.trend, s.source.trend, "source.trend");
    draw(e.trend2, s.source.trend2, "source.trend2");
  }
  const bool synth = s.source.kind == SourceSpec::Kind::Synth;
  if (synth || s.exam) {
    std::string block = fmt::format("\n# ---- rig run: this run's exam (rig run --seed {} reproduces it) ----\n", d.seed);
    if (synth) block += fmt::format("# source.seed = {}  # {}\n", d.seed, d.seed_source);
    for (const auto& [key, value] : d.values) block += fmt::format("# {} = {}  # [exam]\n", key, value);
    if (!s.content.empty() && s.content.back() != '\n') s.content += '\n';
    s.content += block;
    s.sha256 = sha256_hex(s.content);
  }
  s.drawn = std::move(d);
}

void pin_board_clock(Scenario& s, double clock_hz, const std::string& source) {
  s.board.clock_hz = clock_hz;
  s.board.clock_source = source;
  for (auto& c : s.acceptance)
    if (c.metric == "board_clock_error") return;
  Criterion c = board_criterion("board_clock_error", "clock_hz", 0, Comparator::at_most, s.board.clock_tolerance);
  c.keys = {"board.clock_hz (" + source + ")"};
  std::size_t at = 0;  // after the scenario's other [board] criteria
  while (at < s.acceptance.size() && s.acceptance[at].keys.front().rfind("board.", 0) == 0) ++at;
  s.acceptance.insert(s.acceptance.begin() + static_cast<std::ptrdiff_t>(at), std::move(c));
}

Scenario parse_scenario(const std::string& text, const fs::path& file, const fs::path& shared_dir, RecordCheck record) {
  toml::table root;
  try {
    root = toml::parse(text, file.string());
  } catch (const toml::parse_error& e) {
    throw InputError(file.string(), e.source().begin.line, "",
                     "TOML syntax: " + rig::escape_bytes(e.description()));  // it may quote a byte that is not UTF-8
  }
  Scenario s;
  s.file = file;
  s.content = text;
  s.sha256 = sha256_hex(text);
  TableReader r(root, "", file);
  s.name = r.required_string("name");
  for (char c : s.name)
    if (static_cast<unsigned char>(c) < 0x20) r.fail(r.find("name"), "name", "must not contain control characters");
  s.purpose = r.string("purpose").value_or("");
  s.reproduces = r.one_of("reproduces", "", {"paper-table2"});

  const toml::table* source = r.table("source");
  if (!source) r.fail(nullptr, "source", "required table [source] is missing");
  TableReader sr(*source, "source", file);
  s.source = read_source(sr, file, shared_dir, record);

  if (const toml::node* sig = r.find("signals")) {
    if (!sig->is_array_of_tables()) r.fail(sig, "signals", "expected [[signals]] tables");
    std::size_t i = 0;
    for (const auto& t : *sig->as_array()) {
      TableReader gr(*t.as_table(), fmt::format("signals[{}]", i++), file);
      s.signals.push_back(read_signal(gr));
    }
  }

  if (const toml::table* dyn = r.table("dynamics")) {
    TableReader dr(*dyn, "dynamics", file);
    s.dynamics = read_dynamics(dr);
  }

  const toml::table* filter = r.table("filter");
  if (!filter) r.fail(nullptr, "filter", "required table [filter] is missing");
  TableReader fr(*filter, "filter", file);
  s.filter = read_filter(fr, file, shared_dir);

  if (const toml::table* link = r.table("link")) {
    TableReader lr(*link, "link", file);
    s.link = read_link(lr, file);
  }

  if (const toml::table* cal = r.table("calibration")) {
    TableReader cr(*cal, "calibration", file);
    s.calibration = read_calibration(cr);
  }
  if (const toml::table* scoring = r.table("scoring")) {
    TableReader sr2(*scoring, "scoring", file);
    s.scoring = read_scoring(sr2);
  }

  std::vector<Criterion> board_criteria;
  if (const toml::table* board = r.table("board")) {
    TableReader br(*board, "board", file);
    s.board = read_board(br, file, board_criteria);
  }
  if (const toml::table* exam = r.table("exam")) {
    TableReader er(*exam, "exam", file);
    s.exam = read_exam(er);
    s.exam->line = static_cast<int>(line_of(*r.find("exam")));
    const bool synth = s.source.kind == SourceSpec::Kind::Synth;
    auto refuse = [&](const char* key, const std::string& why) { er.fail(er.find(key), key, why); };
    if (s.exam->r_over_q && s.filter.r_rule != "ratio")
      refuse("r_over_q", fmt::format("draws [filter] r_over_q, but the filter's r_rule is \"{}\"", s.filter.r_rule));
    for (const char* key : {"bias", "trend", "trend2"})
      if (!synth && er.find(key)) refuse(key, "draws a synthesized source's [source] key; this source is a replay");
  }

  const toml::table* acc = r.table("acceptance");
  if (!acc) r.fail(nullptr, "acceptance", "required table [acceptance] is missing (a run needs criteria)");
  TableReader ar(*acc, "acceptance", file);
  s.acceptance = read_acceptance(ar, s.notes, file);
  const std::string waiver_key(rate_fidelity_rule().waiver_key);
  const std::optional<std::string> waiver = ar.string(waiver_key);
  const int waiver_line = waiver ? static_cast<int>(line_of(*ar.find(waiver_key))) : 0;
  ar.reject_unknown();
  if (s.acceptance.empty()) ar.fail(nullptr, "acceptance", "states no criterion");
  s.acceptance.insert(s.acceptance.begin(), board_criteria.begin(), board_criteria.end());
  r.reject_unknown();
  check_criteria_needs(s);
  check_rate_fidelity(s, waiver, waiver_line);
  return s;
}

Scenario load_scenario(const fs::path& file, const fs::path& shared_dir, RecordCheck record) {
  rig::check_input_file(file.string(), rig::kMaxTextFileBytes, "scenario file");
  std::ifstream in(file, std::ios::binary);
  if (!in) throw InputError(file.string(), "cannot open scenario file");
  std::ostringstream ss;
  ss << in.rdbuf();
  return parse_scenario(ss.str(), file, shared_dir, record);
}

std::vector<fs::path> expand_scenario_paths(const std::vector<fs::path>& args) {
  std::vector<fs::path> out;
  for (const auto& a : args) {
    std::error_code ec;
    if (fs::is_directory(a, ec)) {
      std::vector<fs::path> found;
      for (const auto& e : fs::directory_iterator(a))
        if (e.is_regular_file() && e.path().extension() == ".toml") found.push_back(e.path());
      std::sort(found.begin(), found.end());
      if (found.empty()) throw InputError(a.string(), "directory holds no *.toml scenario");
      out.insert(out.end(), found.begin(), found.end());
    } else if (fs::exists(a, ec)) {
      out.push_back(a);
    } else {
      throw InputError(a.string(), "no such scenario file or directory");
    }
  }
  return out;
}

}  // namespace rig::core
