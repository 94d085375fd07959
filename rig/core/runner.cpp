// One scenario end to end. The order of work matters for the database's guarantees: the run is
// recorded as 'running' before any sample moves, and it only becomes passed/failed in the single
// transaction that also stores its metrics and streams (rig/db). Anything thrown on the way is
// turned into an 'aborted' run with the reason (OpenHTF's phase-executor pattern).
#include "rig/core/runner.hpp"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <regex>
#include <stdexcept>

#include <fmt/format.h>

#include "c3x_float.h"
#include "drivers/fault_injector.hpp"
#include "drivers/link_session.hpp"
#include "drivers/open_transport.hpp"
#include "kf_host.hpp"
#include "rig/analysis/allan.hpp"
#include "rig/analysis/arma.hpp"
#include "rig/analysis/detrend.hpp"
#include "rig/analysis/model_file.hpp"
#include "rig/analysis/record_io.hpp"
#include "rig/analysis/synth.hpp"
#include "rig/core/scoring.hpp"
#include "rig/db/run_json.hpp"
#include "rig/support/errors.hpp"
#include "wire.h"

namespace rig::core {
namespace {

namespace an = rig::analysis;
using rig::db::Metric;

constexpr double kVc33InstructionsPerSecond = 75e6;  // TMS320VC33-150: 75 MIPS

// A failure of a run step, with the step's name; becomes the aborted run's reason.
struct RunFailure : std::runtime_error {
  using std::runtime_error::runtime_error;
};

struct Source {
  std::vector<double> drift;   // bias + trend + drift (+ noise): what a static gyro outputs
  std::vector<double> signal;  // rate signals added on top (zero when none)
  double rate_hz = 0;
};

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

Source build_source(const Scenario& sc) {
  Source src;
  const SourceSpec& s = sc.source;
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
    src.drift = an::synthesize(spec, s.samples, s.seed);
    src.rate_hz = s.rate_hz;
  } else {
    an::ReadOptions ro;
    ro.format = s.format == "f32" ? an::RecordFormat::kF32 : s.format == "f64" ? an::RecordFormat::kF64 : an::RecordFormat::kCsv;
    if (!s.column.empty()) ro.column = s.column;
    if (s.rate_hz > 0) ro.rate_hz = s.rate_hz;
    ro.min_samples = s.offset + 1000;
    an::Record rec = an::read_record(s.file.string(), ro);
    std::size_t end = rec.values.size();
    if (s.samples > 0) end = std::min(end, s.offset + s.samples);
    src.drift.assign(rec.values.begin() + static_cast<std::ptrdiff_t>(s.offset),
                     rec.values.begin() + static_cast<std::ptrdiff_t>(end));
    src.rate_hz = rec.rate_hz;
  }
  src.signal.assign(src.drift.size(), 0.0);
  for (const auto& sig : sc.signals)
    for (std::size_t k = 0; k < src.signal.size(); ++k)
      src.signal[k] += signal_at(sig, static_cast<double>(k) / src.rate_hz);
  return src;
}

an::ArmaOrder parse_order(const std::string& text, const Scenario& sc) {
  std::smatch m;
  static const std::regex arma(R"(ARMA\((\d),(\d)\))"), ar(R"(AR\((\d)\))"), ma(R"(MA\((\d)\))");
  if (std::regex_match(text, m, arma)) return {std::stoi(m[1]), std::stoi(m[2])};
  if (std::regex_match(text, m, ar)) return {std::stoi(m[1]), 0};
  if (std::regex_match(text, m, ma)) return {0, std::stoi(m[1])};
  throw InputError(sc.file.string(), std::nullopt, "filter.fit",
                   fmt::format("expected an order like \"ARMA(2,1)\" or \"AR(2)\", got \"{}\"", text));
}

struct FilterPlan {
  dsp::filter::ModelCoefficients model;
  std::string model_source;        // "fit ARMA(2,1)", "paper", or the file
  std::optional<an::ArmaFit> fit;
  an::TrendFit trend;
};

FilterPlan plan_filter(const Scenario& sc, const Source& src) {
  FilterPlan plan;
  // Bias and trend come from the static drift (a calibration before motion), the paper's
  // section-3 pre-processing: mean removal and the F-tested polynomial trend.
  an::DetrendResult dt = an::detrend(src.drift, src.rate_hz);
  plan.trend = dt.trend;
  std::vector<double> phi, theta;
  double sigma2 = 0;
  std::optional<double> residual_variance;
  const FilterSpec& f = sc.filter;
  if (f.model == "fit") {
    an::ArmaFit fit = an::fit_arma(dt.residual, parse_order(f.fit, sc));
    if (!fit.converged) throw RunFailure(fmt::format("model fit: {} did not converge", fit.name()));
    phi = fit.ar;
    theta = fit.ma;
    sigma2 = fit.sigma2;
    residual_variance = fit.residual_variance;
    plan.model_source = "fit " + fit.name();
    plan.fit = std::move(fit);
  } else {
    an::DriftModel m = f.model == "paper" ? an::paper_model() : an::read_model_file(f.model);
    phi = m.ar;
    theta = m.ma;
    sigma2 = m.sigma2;
    plan.model_source = f.model == "paper" ? "paper" : f.model;
  }
  const double q = f.q_rule == "model" ? sigma2 : f.q_value;
  double r = 0;
  if (f.r_rule == "ratio") {
    r = f.r_over_q * q;
  } else if (f.r_rule == "value") {
    r = f.r_value;
  } else {  // residual: variance of the model's one-step estimation error
    if (!residual_variance) {
      auto res = an::arma_residuals(dt.residual, phi, theta);
      residual_variance = variance_of(res);
    }
    r = *residual_variance;
  }
  auto& mc = plan.model;
  mc.form = f.form == FilterSpec::Form::Paper ? dsp::filter::Form::paper
          : f.form == FilterSpec::Form::Arma  ? dsp::filter::Form::arma
                                              : dsp::filter::Form::steady;
  mc.phi = phi;
  mc.theta = theta;
  mc.sigma2 = q;
  mc.r = r;
  mc.p0 = f.p0;
  auto coef = [&](std::size_t i) { return i < dt.trend.coefficients.size() ? dt.trend.coefficients[i] : 0.0; };
  mc.bias = coef(0);
  mc.trend1_per_s = coef(1);
  mc.trend2_per_s2 = coef(2);
  mc.dt_s = 1.0 / src.rate_hz;
  return plan;
}

wire_configure to_wire(const kf_config& k) {
  wire_configure w{};
  w.form = k.form;
  w.p = k.p;
  w.q = k.q;
  for (int i = 0; i < 4; ++i) w.phi_word[i] = k.phi_word[i];
  for (int i = 0; i < 3; ++i) w.theta_word[i] = k.theta_word[i];
  w.q_word = k.q_word;
  w.r_word = k.r_word;
  w.p0_word = k.p0_word;
  for (int i = 0; i < 4; ++i) w.gain_word[i] = k.gain_word[i];
  w.bias_word = k.bias_word;
  w.trend1_word = k.trend1_word;
  w.trend2_word = k.trend2_word;
  w.dt_word = k.dt_word;
  return w;
}

std::string float_format_name(unsigned f) {
  switch (f) {
    case WIRE_FLOAT_C3X: return "c3x";
    case WIRE_FLOAT_IEEE32: return "ieee32";
    case WIRE_FLOAT_DOUBLE: return "double";
    default: return fmt::format("unknown({})", f);
  }
}

std::string comparison_of(Criterion::Op op) { return op == Criterion::Op::AtLeast ? ">=" : "<="; }

// Collects metrics; a metric that a scenario criterion names gets its limit and verdict.
class MetricSheet {
 public:
  explicit MetricSheet(const std::vector<Criterion>& criteria) : criteria_(criteria) {}

  void add(std::string name, double value, std::string unit, nlohmann::json detail = nullptr) {
    Metric m;
    m.name = std::move(name);
    m.value = value;
    m.unit = std::move(unit);
    m.detail = std::move(detail);
    metrics_.push_back(std::move(m));
  }

  // Applies every criterion; a criterion on a metric that was not measured fails loudly.
  std::vector<std::string> judge() {
    std::vector<std::string> failures;
    for (const auto& c : criteria_) {
      Metric* target = nullptr;
      for (auto& m : metrics_)
        if (m.name == c.metric && !m.limit_value) { target = &m; break; }
      if (!target) {
        // The same metric limited twice (e.g. gain min and max): add a second row.
        for (auto& m : metrics_)
          if (m.name == c.metric) { metrics_.push_back(m); target = &metrics_.back(); break; }
      }
      if (!target) {
        Metric m;
        m.name = c.metric;
        m.value = std::nan("");
        metrics_.push_back(m);
        target = &metrics_.back();
      }
      target->comparison = comparison_of(c.op);
      target->limit_value = c.limit;
      target->limit_text = fmt::format("{} {:g}", target->comparison, c.limit);
      const bool pass = std::isfinite(target->value) &&
                        (c.op == Criterion::Op::AtLeast ? target->value >= c.limit : target->value <= c.limit);
      target->pass = pass;
      if (!pass)
        failures.push_back(std::isfinite(target->value)
                               ? fmt::format("{} = {:.6g}, limit {}", c.metric, target->value, target->limit_text)
                               : fmt::format("{} was not measured (limit {})", c.metric, target->limit_text));
    }
    return failures;
  }
  std::vector<Metric>& metrics() { return metrics_; }

 private:
  const std::vector<Criterion>& criteria_;
  std::vector<Metric> metrics_;
};

nlohmann::json interval_json(const Interval& i) {
  return {{"ci", {i.lo, i.hi}}, {"confidence", i.confidence}, {"method", fmt::format("batch means, {} batches", i.batches)}};
}

void add_allan(MetricSheet& sheet, const char* prefix, std::span<const double> y, double rate_hz) {
  auto factors = an::allan_factors(y.size(), an::TauSpacing::kOctave);
  an::AllanCurve curve = an::allan_deviation(y, rate_hz, factors);
  an::NoiseTerms terms = an::read_noise_terms(curve);
  nlohmann::json tau = nlohmann::json::array(), adev = nlohmann::json::array();
  for (const auto& p : curve.points) {
    tau.push_back(p.tau_s);
    adev.push_back(p.adev);
  }
  sheet.add(fmt::format("{}_arw", prefix), terms.arw.found ? terms.arw.value : std::nan(""), "units*sqrt(s)",
            {{"tau", tau}, {"adev", adev}});
  sheet.add(fmt::format("{}_bias_instability", prefix),
            terms.bias_instability.found ? terms.bias_instability.value : std::nan(""), "units");
}

}  // namespace

int exit_code_for(const std::vector<RunOutcome>& outcomes) {
  int code = kExitOk;
  for (const auto& o : outcomes) {
    if (o.status == RunOutcome::Status::Error) return kExitError;
    if (o.status == RunOutcome::Status::Failed) code = kExitAcceptance;
  }
  return code;
}

RunOutcome run_scenario(const Scenario& sc, const RunOptions& options) {
  using Clock = std::chrono::steady_clock;
  const auto t0 = Clock::now();
  RunOutcome out;
  out.scenario = sc.name;
  out.file = sc.file;

  rig::db::ResultsDb db = [&] {
    try {
      return rig::db::ResultsDb::open(options.db_path);
    } catch (const std::exception& e) {
      throw InputError(options.db_path, std::string("results database: ") + e.what());
    }
  }();
  const std::string port = options.port.value_or(sc.link.port);
  rig::db::RunInfo info;
  info.scenario_ref = db.upsert_scenario(sc.name, sc.file.string(), sc.content);
  info.operator_name = options.operator_name;
  if (info.operator_name.empty()) {
    const char* user = std::getenv("USER");
    info.operator_name = user ? user : "unknown";
  }
  info.rig_version = options.rig_version;
  info.port = port;
  if (sc.source.kind == SourceSpec::Kind::Synth) info.seed = static_cast<std::int64_t>(sc.source.seed);

  std::int64_t run_id = 0;
  std::string step = "source";
  try {
    Source src = build_source(sc);
    out.samples = src.drift.size();
    step = "model fit and filter design";
    FilterPlan plan = plan_filter(sc, src);
    dsp::filter::FilterDesign design = dsp::filter::design_filter(plan.model);

    // What the board receives: C3x single words of drift + signal.
    std::vector<std::uint32_t> input_words(src.drift.size());
    for (std::size_t k = 0; k < input_words.size(); ++k)
      input_words[k] = c3x_from_double(src.drift[k] + src.signal[k]);

    step = "open port " + port;
    drivers::PortOptions po;
    po.emulator_path = options.emulator_path;
    po.emulator_args = sc.link.emulator_args;
    // The verdict table is the output; the emulator's own log stays quiet unless asked for
    // (emulator_args = ["--log-level", "info"]) or something goes wrong.
    if (std::find(po.emulator_args.begin(), po.emulator_args.end(), "--log-level") == po.emulator_args.end()) {
      po.emulator_args.push_back("--log-level");
      po.emulator_args.push_back("error");  // warn would log every frame a noisy line breaks
    }
    if (sc.link.baud > 0) {
      po.serial.baud = static_cast<unsigned>(sc.link.baud);
      po.emulator_args.push_back("--baud");
      po.emulator_args.push_back(std::to_string(sc.link.baud));
    }
    auto opened = drivers::open_transport(port, po);
    if (!opened) throw RunFailure(opened.error().message);
    std::unique_ptr<drivers::Transport> transport = std::move(opened.value());
    drivers::FaultInjector* faults = nullptr;
    if (sc.link.faults) {
      const FaultSpec& f = *sc.link.faults;
      drivers::DirectionFaults d;
      d.corrupt_byte_p = f.corrupt;
      d.drop_byte_p = f.drop_bytes;
      d.drop_frame_p = f.drop_frames;
      d.dup_frame_p = f.duplicate;
      d.delay_ms = f.delay_ms;
      d.stall_at_frame = f.stall_at_frame;
      d.stall_ms = f.stall_ms;
      auto fi = std::make_unique<drivers::FaultInjector>(std::move(transport), drivers::FaultPlan::both(d), f.seed);
      faults = fi.get();
      transport = std::move(fi);
    }

    drivers::SessionOptions so;
    so.batch_samples = static_cast<unsigned>(sc.link.batch);
    so.window_frames = static_cast<unsigned>(sc.link.window);
    so.frame_timeout_ms = sc.link.timeout_ms;
    so.link_timeout_ms = std::max(3000, 3 * sc.link.timeout_ms);
    // A dead board is caught by link_timeout_ms (no valid frame at all); the per-batch budget only
    // has to outlast bad luck: at 1 % corrupted bytes a round trip of two 50-byte frames fails
    // 65 % of the time, and 0.65^16 (the drivers' default) happens once a run.
    so.max_transmissions = 200;
    // The adaptive timer keeps its own 10 ms granularity floor (drivers); a 40 ms floor on top
    // made a noisy but fast line (the unpaced emulator: RTT ~0.1 ms) spend its time waiting.
    so.min_frame_timeout_ms = 10;
    if (sc.link.faults && sc.link.faults->stall_ms > 0) {
      // A stall must outlast neither the link timeout nor the retransmission budget: with the
      // adaptive timeout near its floor, a batch is resent every min_frame_timeout_ms.
      so.link_timeout_ms = std::max(so.link_timeout_ms, 2 * sc.link.faults->stall_ms + sc.link.timeout_ms);
      so.max_transmissions = std::max(so.max_transmissions, 200 + 2 * sc.link.faults->stall_ms / so.min_frame_timeout_ms);
    }
    so.run_timeout_ms = sc.link.run_timeout_s > 0
                            ? sc.link.run_timeout_s * 1000
                            : static_cast<int>(60000 + (sc.link.baud > 0 ? 20.0 * 1000.0 * 10.0 * 4.0 / sc.link.baud : 0.05) *
                                                           static_cast<double>(input_words.size()));
    drivers::LinkSession session(*transport, so);

    step = "handshake";
    auto hello = session.handshake();
    if (!hello) throw RunFailure(hello.error().message);
    const drivers::BoardInfo board = hello.value();
    rig::db::BoardInfo bi{board.board_id, board.fw_version, float_format_name(board.float_format)};
    info.board_ref = db.upsert_board(bi);
    out.board = fmt::format("board {} fw {} {}", board.board_id, rig::db::fw_version_string(board.fw_version),
                            bi.float_format);
    run_id = db.begin_run(info);
    out.run_id = run_id;

    step = "configure";
    auto configured = session.configure(to_wire(design.config));
    if (!configured) throw RunFailure(configured.error().message);

    step = "stream";
    std::vector<std::uint32_t> board_words(input_words.size());
    auto streamed = session.stream(input_words, board_words, options.progress);
    if (!streamed) throw RunFailure(streamed.error().message);
    transport->close();

    step = "scoring";
    std::vector<double> raw(input_words.size()), filtered(input_words.size());
    for (std::size_t k = 0; k < raw.size(); ++k) {
      raw[k] = c3x_to_double(input_words[k]);
      filtered[k] = c3x_to_double(board_words[k]);
    }
    dsp::filter::ReferenceFilter reference(design.config);
    std::vector<double> ref = reference.run(input_words);

    MetricSheet sheet(sc.acceptance);
    Interval vr = variance_reduction(raw, filtered);
    sheet.add("variance_reduction", vr.value, "ratio", interval_json(vr));
    Interval ms = mean_shift(raw, filtered);
    const double raw_sd = std::sqrt(variance_of(raw));
    sheet.add("mean_shift", ms.value, "units", interval_json(ms));
    sheet.add("mean_shift_abs", std::abs(ms.value), "units");
    sheet.add("mean_shift_sigma", std::abs(ms.value) / raw_sd, "sigma",
              {{"signed_ci", {ms.lo / raw_sd, ms.hi / raw_sd}}, {"raw_sigma", raw_sd}});
    // The signed shift's interval, beside the absolute value the criterion limits.
    sheet.metrics()[sheet.metrics().size() - 2].detail = {{"signed_ci", {ms.lo, ms.hi}}};
    out.table2 = {mean_of(raw), mean_of(filtered), lag1_autocovariance(raw), lag1_autocovariance(filtered),
                  variance_of(raw), variance_of(filtered)};
    sheet.add("raw_mean", out.table2.raw_mean, "units");
    sheet.add("filtered_mean", out.table2.filtered_mean, "units");
    sheet.add("raw_variance", out.table2.raw_variance, "units^2");
    sheet.add("filtered_variance", out.table2.filtered_variance, "units^2");
    sheet.add("raw_covariance", out.table2.raw_covariance, "units^2");
    sheet.add("filtered_covariance", out.table2.filtered_covariance, "units^2");
    Deviation dev = deviation(filtered, ref);
    sheet.add("max_reference_deviation", dev.max_abs, "units",
              {{"worst_index", dev.worst_index}, {"board", filtered[dev.worst_index]}, {"reference", ref[dev.worst_index]}});
    sheet.add("rms_reference_deviation", dev.rms, "units");
    if (board.float_format == WIRE_FLOAT_C3X || board.float_format == WIRE_FLOAT_IEEE32) {
      dsp::filter::ModelledFilter modelled(design.config, board.float_format == WIRE_FLOAT_C3X
                                                              ? dsp::filter::Arithmetic::c3x
                                                              : dsp::filter::Arithmetic::ieee32);
      std::vector<std::uint32_t> expect = modelled.run(input_words);
      std::size_t mismatches = 0, first = 0;
      for (std::size_t k = 0; k < expect.size(); ++k)
        if (expect[k] != board_words[k] && mismatches++ == 0) first = k;
      sheet.add("modelled_mismatch", static_cast<double>(mismatches), "samples",
                mismatches ? nlohmann::json{{"first_index", first}} : nlohmann::json(nullptr));
    }
    add_allan(sheet, "raw", raw, src.rate_hz);
    add_allan(sheet, "filtered", filtered, src.rate_hz);
    if (!sc.signals.empty()) {
      std::vector<double> response(filtered.size());
      for (std::size_t k = 0; k < response.size(); ++k) {
        const double t = static_cast<double>(k) / src.rate_hz;
        response[k] = filtered[k] - (plan.model.bias + plan.model.trend1_per_s * t + plan.model.trend2_per_s2 * t * t);
      }
      Tracking tr = tracking(src.signal, response, src.rate_hz, static_cast<std::size_t>(5 * src.rate_hz));
      sheet.add("tracking_error_rms", tr.rms_error, "units", {{"samples", tr.samples}});
      sheet.add("tracking_delay_s", tr.delay_s, "s");
      sheet.add("tracking_gain", tr.gain, "ratio");
    }
    const drivers::LinkStats& ls = *streamed;
    sheet.add("link_unrecovered_errors", 0.0, "count");
    sheet.add("link_crc_errors", static_cast<double>(ls.crc_errors), "count");
    sheet.add("link_retransmits", static_cast<double>(ls.retransmits), "count");
    sheet.add("link_timeouts", static_cast<double>(ls.timeouts), "count");
    sheet.add("link_resyncs", static_cast<double>(ls.resyncs), "count");
    sheet.add("link_duplicates", static_cast<double>(ls.duplicates), "count");
    sheet.add("link_board_resets", static_cast<double>(ls.board_resets), "count");
    sheet.add("link_samples_per_second", ls.samples_per_s, "samples/s");
    sheet.add("link_rtt_median_ms", ls.rtt_median_ms, "ms");
    sheet.add("link_rtt_p99_ms", ls.rtt_p99_ms, "ms");
    const double cycles = ls.batch_samples ? ls.board_cycles_per_batch_mean / ls.batch_samples : 0.0;
    sheet.add("cycles_per_sample", cycles, "cycles");
    sheet.add("cpu_budget_fraction", cycles * src.rate_hz / kVc33InstructionsPerSecond, "fraction",
              {{"rate_hz", src.rate_hz}, {"mips", kVc33InstructionsPerSecond / 1e6}});
    sheet.add("filter_q", plan.model.sigma2, "units^2", {{"model", plan.model_source}});
    sheet.add("filter_r", plan.model.r, "units^2", {{"rule", sc.filter.r_rule}});
    sheet.add("trend_degree", plan.trend.degree, "degree", {{"coefficients", plan.trend.coefficients}, {"method", plan.trend.method}});
    if (plan.fit) {
      sheet.add("model_loglik", plan.fit->loglik, "nats",
                {{"name", plan.fit->name()}, {"ar", plan.fit->ar}, {"ma", plan.fit->ma}, {"sigma2", plan.fit->sigma2}});
    }

    std::vector<std::string> failures = sheet.judge();
    nlohmann::json link_json = ls.to_json();
    if (faults) link_json["faults"] = {{"to_board", faults->to_board_counters().to_json()},
                                       {"from_board", faults->from_board_counters().to_json()}};
    std::vector<rig::db::Stream> streams = {
        rig::db::Stream::from_c3x_words(rig::db::StreamKind::kRaw, src.rate_hz, input_words),
        rig::db::Stream::from_c3x_words(rig::db::StreamKind::kBoard, src.rate_hz, board_words),
        rig::db::Stream::from_doubles(rig::db::StreamKind::kReference, src.rate_hz, ref)};
    out.status = failures.empty() ? RunOutcome::Status::Passed : RunOutcome::Status::Failed;
    std::string reason;
    for (const auto& f : failures) reason += (reason.empty() ? "" : "; ") + f;
    out.reason = reason;
    out.metrics = sheet.metrics();
    step = "store";
    db.finish_run(run_id, failures.empty() ? rig::db::RunStatus::kPassed : rig::db::RunStatus::kFailed, reason,
                  static_cast<std::int64_t>(raw.size()), out.metrics, streams, link_json);
  } catch (const std::exception& e) {
    out.status = RunOutcome::Status::Error;
    out.reason = fmt::format("{}: {}", step, e.what());
    try {
      if (run_id == 0) {
        run_id = db.begin_run(info);
        out.run_id = run_id;
      }
      db.abort_run(run_id, out.reason);
    } catch (const std::exception& e2) {
      out.reason += fmt::format(" (and the run could not be recorded as aborted: {})", e2.what());
    }
  }
  out.duration_s = std::chrono::duration<double>(Clock::now() - t0).count();
  if (out.run_id) {
    if (auto rec = db.get_run(out.run_id)) {
      auto metrics = db.get_metrics(out.run_id);
      out.json = rig::db::run_to_json(*rec, metrics);
    }
  }
  return out;
}

}  // namespace rig::core
