// One run as phases, each a small unit with a typed input and output (OpenHTF's phase executor
// is the model):
//
//   source -> calibrate -> plan -> connect -> stream -> score -> record
//
//   source     SourceRecord  the record the board is fed (+ the truth, for synthesized sources)
//   calibrate  Calibration   the held-out split; bias, trend, model fit on the calibration segment
//   plan       Plan          Q, R, the filter design, the C3x input words, the settling margin
//   connect    BoardLink     transport opened (passed in), handshake, CONFIGURE
//   stream     Capture       the board's output words, link statistics, end-of-stream STATUS
//   score      Scores        every metric of the registry this run can measure, and the verdicts
//   record                   the result sinks (database, console, JUnit), rig/core/run_sinks.hpp
//
// A phase throws on failure; the orchestrator (runner.cpp) records which phase failed and, for a
// link failure, the drivers' ErrorKind. Pure computation lives in the phases that need no board
// (source, calibrate, plan, score): they are tested without one.
#pragma once

#include <cmath>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "drivers/errors.hpp"
#include "drivers/expected.hpp"
#include "drivers/link_session.hpp"
#include "drivers/open_transport.hpp"
#include "drivers/transport.hpp"
#include "kf_host.hpp"
#include "rig/analysis/arma.hpp"
#include "rig/analysis/dynamics.hpp"
#include "rig/analysis/detrend.hpp"
#include "rig/core/scenario.hpp"
#include "rig/db/results_db.hpp"

namespace drivers {
class FaultInjector;
}

namespace rig::core {

enum class Phase { source, calibrate, plan, connect, stream, score, record };
std::string_view to_string(Phase p) noexcept;

// A phase's failure; `kind` is the drivers' ErrorKind when the link or the board failed.
class PhaseError : public std::runtime_error {
 public:
  PhaseError(Phase phase, const std::string& message, drivers::ErrorKind kind = drivers::ErrorKind::none)
      : std::runtime_error(message), phase_(phase), kind_(kind) {}
  Phase phase() const noexcept { return phase_; }
  drivers::ErrorKind kind() const noexcept { return kind_; }

 private:
  Phase phase_;
  drivers::ErrorKind kind_;
};

// ---- source ----

// What a synthesized source is made of: measured(k) = bias + trend t + trend2 t^2 + drift(k) +
// signal(k), t = k / rate_hz. An ideal drift compensator outputs truth(k) = the same without
// drift(k).
struct Truth {
  double bias = 0.0, trend = 0.0, trend2 = 0.0;
  std::vector<double> drift;  // the stochastic part (ARMA + added white noise)
  double at(std::size_t k, double rate_hz, double signal) const;
};

// The scenario's [dynamics] test signal, placed in the record.
struct DynamicsTest {
  std::size_t start = 0;               // record sample of the test signal's sample 0
  rig::analysis::TestSignal signal;    // its segments count from `start`
  std::size_t end() const { return start + signal.rate.size(); }
};

struct SourceRecord {
  std::vector<double> measured;  // what the gyro outputs: drift, bias, trend and the rate signals
  std::vector<double> signal;    // the rate signals alone, [[signals]] and [dynamics] (zero where none;
                                 // empty after release_after_source when the scenario has none)
  std::optional<DynamicsTest> dynamics;
  double rate_hz = 0.0;
  std::string unit;              // the scenario's signal unit
  std::optional<Truth> truth;    // synthesized sources only
};
// Throws PhaseError(source) for a sample the board's C3x single precision cannot hold (it would be
// saturated, never filtered as given) and for more than rig::kMaxRunSamples samples.
SourceRecord source_phase(const Scenario& scenario);
// A run frees what no later phase reads, so a long run does not hold its samples as doubles
// and as words at once (docs/performance.md, "Memory"): after the source phase the truth's
// drift and an all-zero signal (left empty when the scenario has no rate signal); after the
// plan phase `measured` (the plan's input words are the input from then on).
void release_after_source(const Scenario& scenario, SourceRecord& source);
void release_after_plan(SourceRecord& source);

// ---- calibrate ----

struct Window {
  std::size_t begin = 0, end = 0;  // samples [begin, end)
  std::size_t size() const { return end > begin ? end - begin : 0; }
};

// The held-out split and the rate-signal windows, in samples.
struct Segments {
  std::size_t total = 0;
  std::size_t calibration_end = 0;    // calibration [0, calibration_end), scored [calibration_end, total)
  std::string rule;                   // how the scenario stated it, e.g. "fraction 0.2 (default)"
  std::vector<Window> signals;        // where each rate signal is active
  Window scored() const { return {calibration_end, total}; }
  // The scored segment without the signal windows and `settle` samples after each.
  std::vector<Window> quiet(std::size_t settle) const;
  nlohmann::json to_json(double rate_hz, std::size_t settle) const;
};

// How the drift model was chosen when the scenario fits it (model = "fit"): the stated order, or,
// when it did not converge (or the fitter refused it), the best converged candidate by the
// scenario's fit_fallback rule. Stored with the run (metric fit_fallback's detail).
struct ModelChoice {
  struct Candidate {
    std::string order;             // "AR(2)", ...
    bool converged = false;
    double loglik = NAN, bic = NAN, residual_variance = NAN;  // NaN when refused
    std::string why;               // why it cannot be used: not converged (Newton decrement), or refused
  };
  std::string stated;              // filter.fit
  std::string rule;                // filter.fit_fallback: "error", "bic" or "paper_rule"
  std::string used;                // the order the filter uses
  bool fallback = false;           // used != stated
  std::string reason;              // why the stated order was not used; empty when it was
  Candidate stated_fit;            // the stated order's own result
  std::vector<Candidate> candidates;  // the fallback's candidates, in the scenario's order
  nlohmann::json to_json() const;
};

struct Calibration {
  Segments segments;
  rig::analysis::TrendFit trend;          // fitted on the calibration segment, t from sample 0
  std::vector<double> phi, theta;         // the drift model the filter uses
  double sigma2 = 0.0;                    // its innovation variance
  std::optional<double> residual_variance;  // one-step error variance, when known
  std::string model_source;               // "fit ARMA(2,1)", "paper", or the model file
  std::optional<rig::analysis::ArmaFit> fit;
  std::optional<ModelChoice> choice;      // model = "fit": how the fitted order was chosen
  double trend_at(double t_s) const;      // bias + trend at time t (what the board removes)
};
// Throws PhaseError(calibrate) for a split that leaves too little on either side, or a rate
// signal inside the calibration segment (the calibration must see the gyro at rest).
Calibration calibrate_phase(const Scenario& scenario, const SourceRecord& source);

// The model metrics of the calibration (model_loglik, fit_fallback) when the scenario fits its
// model; the score phase calls it.
class MetricSheet;
void add_fit_metrics(const Calibration& calibration, MetricSheet& sheet);

// One line naming the drift model a run's filter used, from its stored metrics (model_loglik,
// fit_fallback, filter_q): the order, its coefficients, and the fallback when one happened, e.g.
// "ARMA(1,1) phi = (0.1056), theta = (0.0742), sigma2 = 0.1178; fallback (bic): ARMA(2,1) did not
// converge ...". Empty when the metrics say nothing about the model. For the console and `rig show`.
std::string model_summary(std::span<const rig::db::Metric> metrics);

// Smallest calibration and scored segments a run accepts.
inline constexpr std::size_t kMinCalibrationSamples = 200;
inline constexpr std::size_t kMinScoredSamples = 400;

// ---- plan ----

struct Plan {
  dsp::filter::ModelCoefficients model;
  dsp::filter::FilterDesign design;
  std::vector<std::uint32_t> input_words;  // C3x words of `measured`: exactly what the board receives
  std::size_t settle_samples = 0;          // settling margin after a rate signal (ScoringSpec)
  double closed_loop_radius = 0.0;         // spectral radius of (I - K Z) T
};
Plan plan_phase(const Scenario& scenario, const SourceRecord& source, const Calibration& calibration);

// Samples for the steady-state filter's impulse response to fall below 1e-3: the settling margin
// when the scenario states none. From the spectral radius of the closed loop (I - K Z) T.
std::size_t settling_samples(const dsp::filter::FilterDesign& design, double* radius = nullptr);

// ---- connect ----

using TransportFactory = std::function<drivers::Expected<std::unique_ptr<drivers::Transport>, drivers::Error>(
    const std::string& port, const drivers::PortOptions& options)>;

struct ConnectOptions {
  std::string port;                 // resolved: --port or the scenario's
  std::optional<unsigned> baud;     // the line's baud (lab configuration); else the scenario's [link] baud
  std::string emulator_path;
  TransportFactory open_transport;  // empty: drivers::open_transport
};

// How long the stream may go without a valid frame and without new output (docs/link.md
// "Timeouts"), from the line's real baud (0: unknown, kAssumedBaud assumed) and the rate a board
// within its CPU budget keeps (batch / rate of real time a batch). No bound grows with the run.
inline constexpr double kAssumedBaud = 9600;
struct StreamBounds {
  unsigned baud = 0;                // the line's baud as the rig knows it; 0 = unknown
  double frame_line_ms = 0;         // one SAMPLES or FILTERED frame on the line
  double batch_board_ms = 0;        // one batch on a board within its budget
  double link_timeout_ms = 0;       // no valid frame while a reply is awaited
  double progress_timeout_ms = 0;   // no new output while a reply is awaited
};
StreamBounds stream_bounds(const Scenario& scenario, std::optional<unsigned> baud, double rate_hz);
// The line's real baud where the rig knows it (`stated`: rig.toml's baud), else nullopt: an
// rfc2217:// port's (the URL's ?baud=, else stated, else the scenario's [link] baud, else 115200:
// what the rig asks for), a serial port's (the rig sets it the same way), a spawned emulator's last
// --baud (its pacing); a tcp:// port or a pty only when stated or in the scenario (the rig cannot
// see the line behind a socket or a pty).
std::optional<unsigned> known_line_baud(const Scenario& scenario, const std::string& port, std::optional<unsigned> stated);

// The open link to a configured board. Members in this order: the session borrows the transport.
struct BoardLink {
  std::unique_ptr<drivers::Transport> transport;
  drivers::FaultInjector* faults = nullptr;  // inside `transport` when the scenario injects faults
  std::unique_ptr<drivers::LinkSession> session;
  drivers::BoardInfo board;
  StreamBounds bounds;
  BoardLink();
  BoardLink(BoardLink&&) noexcept;
  BoardLink& operator=(BoardLink&&) noexcept;
  ~BoardLink();
};
BoardLink connect_phase(const Scenario& scenario, const Plan& plan, const ConnectOptions& options);

// ---- stream ----

struct Capture {
  std::vector<std::uint32_t> output_words;
  // Empty: the capture is complete. Else the board kept rebooting and the link gave up
  // restarting (a board defect the score phase judges: board_resets, not a link error): why, and
  // only output words [0, valid_samples) are the board's.
  std::string stopped;
  std::size_t valid_samples = 0;
  drivers::LinkStats stats;
  std::vector<std::string> events;
  std::optional<std::uint32_t> end_fault_flags;  // STATUS fault_flags after the stream
  // The STATUS asked after the stream (the board's end state: score phase end_state_mismatch),
  // and the boot_count the link held for the board just before asking: a STATUS with another
  // one means the board rebooted after its last reply.
  std::optional<drivers::BoardStatus> end_status;
  std::uint32_t boot_count_before_status = 0;
  std::uint32_t boot_count_at_start = 0;         // HELLO's, before the first sample
  bool boot_hello_at_end = false;                // a boot HELLO (seq 0) arrived while asking that STATUS
  nlohmann::json link_json;                      // stats, fault-injection counters, events
};
// Throws PhaseError(stream) for a link failure; a board that reboots more often than the link
// repairs ends the capture early instead (Capture::stopped). A paced stream in which more than
// kLinkOverrunLimit of the batches were late because of the link (LinkStats::link_overruns) is a
// link failure too (kind timeout, "the link cannot carry the pace"): the board's real-time
// behaviour went unobserved on too many batches to judge it (docs/link.md "Blame").
inline constexpr double kLinkOverrunLimit = 0.10;
Capture stream_phase(BoardLink& link, const Plan& plan, const drivers::ProgressFn& progress);

// ---- score ----

// The paper's Table 2 figures, as measured on the quiet scored samples.
struct Table2 {
  double raw_mean = 0, filtered_mean = 0;
  double raw_covariance = 0, filtered_covariance = 0;  // lag-1 autocovariance
  double raw_variance = 0, filtered_variance = 0;
};

struct ScoreInput {
  const Scenario& scenario;
  const SourceRecord& source;
  const Calibration& calibration;
  const Plan& plan;
  const Capture& capture;
  const drivers::BoardInfo& board;
};

struct Scores {
  std::vector<rig::db::Metric> metrics;
  std::vector<rig::db::CriterionRecord> criteria;  // one per scenario criterion, in its order
  std::vector<std::string> failures;               // one line per failed criterion
  Table2 table2;
  std::vector<double> reference;                   // the host's double run on the input words
};
Scores score_phase(const ScoreInput& in);

}  // namespace rig::core
