// Scenario files: TOML descriptions of one acceptance run (source, rate signals, filter, link,
// acceptance limits). Loading is strict: an unknown key, a wrong type, a missing field or a limit
// of the wrong sign is an InputError naming the file, line and key. Schema: docs/scenarios.md.
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "drivers/board_types.hpp"
#include "drivers/fault_injector.hpp"
#include "rig/analysis/dynamics.hpp"
#include "rig/analysis/arma.hpp"
#include "rig/core/metric_registry.hpp"

namespace rig::core {

struct SignalSpec {
  enum class Kind { Step, Ramp, Sine };
  Kind kind = Kind::Step;
  double start_s = 0.0;       // when the signal begins
  double duration_s = 0.0;    // ramp: how long it rises (then holds); step/sine: 0 = until the end
  double amplitude = 0.0;     // step height, ramp final value, sine amplitude (the signal unit)
  double frequency_hz = 0.0;  // sine only
};

// [dynamics]: a dynamic test signal in physical units (rig/analysis/dynamics.hpp: lead-in, a
// constant rate, a step, a stepped sine), added to the drift from start_s on. The score phase
// measures the dynamic figures on the board's output and sets them beside the closed form of the
// configured filter. plan.rate_hz is the source's rate (set by the source phase).
struct DynamicsSpec {
  double start_s = 0.0;
  rig::analysis::DynamicsPlan plan;
  int line = 0;  // of start_s, for messages
};

struct SourceSpec {
  enum class Kind { Synth, Replay };
  Kind kind = Kind::Synth;
  // synth
  std::string model = "paper";        // "paper" or a model file (path resolved against the scenario's folder)
  // The synthesis seed. A scenario may fix it (`seed = N`); without one a run draws it (a fresh
  // exam every run, `rig run --seed N` reproduces one): seed_rule says which, draw_exam() sets it.
  std::uint64_t seed = 1;
  enum class SeedRule { fixed, per_run } seed_rule = SeedRule::fixed;
  std::size_t samples = 0;            // synth: how many; replay: 0 = whole record, else at most this many
  double rate_hz = 100.0;
  double bias = 0.0;                  // the signal unit
  double trend = 0.0;                 // signal unit per second
  double trend2 = 0.0;                // signal unit per second^2
  double noise = 0.0;                 // added white noise, standard deviation
  // replay
  std::filesystem::path file;         // resolved; "$SHARED" prefix = ../shared next to the checkout
  std::string column;                 // CSV column (index or header name); empty = first value column
  std::string format = "csv";         // csv | f32 | f64
  std::size_t offset = 0;             // replay: skip this many samples first
  std::string unit = kDefaultSignalUnit;  // the signal's unit; every metric's unit follows from it
};

// The held-out split: the first part of the record is the calibration segment (bias, trend,
// model fit, Q and R are estimated there and nowhere else), the rest is scored. The board filters
// the whole record; the calibration segment is where it converges.
struct CalibrationSpec {
  enum class Rule { Fraction, Seconds, Samples };
  Rule rule = Rule::Fraction;
  double value = 0.2;                 // fraction of the record, seconds, or samples
  int line = 0;
  // The trend removed before the fit (and added back by the board): unset, the paper's F-tested
  // degree; else this degree (0: the mean only, for a gyro at rest whose bias wanders).
  std::optional<int> trend_degree;
};

struct ScoringSpec {
  // Quiet part of the scored segment: no rate signal active and this long after one ends.
  // Unset: the filter's own settling time (its steady-state impulse response below 1e-3).
  std::optional<double> settle_s;
};

struct FilterSpec {
  using Form = drivers::FilterForm;  // the board's forms (paper, arma, steady), names and values
  Form form = Form::paper;
  std::string model = "fit";          // "fit" (fit the source), "paper", or a model file
  std::string fit = "ARMA(2,1)";      // order fitted when model = "fit"
  rig::analysis::ArmaOrder fit_order{2, 1};  // `fit`, parsed
  // When `fit` does not converge (or the fitter refuses it): "error" (the run errors in its
  // calibrate phase), "bic" (the smallest BIC among the candidates that converged) or
  // "paper_rule" (the paper's rule among them: the smallest residual variance).
  std::string fit_fallback = "error";
  std::vector<std::string> fit_candidates;       // names as written ("AR(2)"); default: the paper's orders
  std::vector<rig::analysis::ArmaOrder> fit_candidate_orders;
  // Q = sigma_a^2: "model" takes the model's innovation variance, else q_value.
  std::string q_rule = "model";
  double q_value = 0.0;
  // R: "ratio" -> R = r_over_q * Q; "value" -> r_value; "residual" -> variance of the model's one-step error.
  std::string r_rule = "ratio";
  double r_over_q = 100.0;
  double r_value = 0.0;
  double p0 = 1.0;                    // P(0) = p0 * I
};

// [link.faults]: the drivers' FaultInjector settings, the same in both directions (`rig linkfault`
// fills the same struct from its flags): corrupt -> corrupt_byte_p, drop_bytes -> drop_byte_p,
// drop_frames -> drop_frame_p, duplicate -> dup_frame_p, delay_ms, stall_at_frame, stall_ms.
struct FaultSpec {
  drivers::DirectionFaults line;
  std::uint64_t seed = 1;
};

struct LinkSpec {
  std::string port = "emulator";      // --port overrides
  int baud = 0;                       // emulator pacing; 0 = unpaced
  int batch = static_cast<int>(drivers::kMaxBatchSamples);  // samples per SAMPLES frame (default: the most)
  int window = 8;                     // frames in flight
  int timeout_ms = 1000;              // per-frame reply timeout
  int run_timeout_s = 0;              // an absolute cap on the whole stream; 0 = none (progress bounds it: phase_board)
  std::vector<std::string> emulator_args;
  std::optional<FaultSpec> faults;
  // Paced: batches leave no earlier than their samples would arrive from the gyro at the source's
  // rate, and replies later than overrun_deadline_ms after that count as overruns (0: the
  // window's span, drivers SessionOptions).
  bool paced = false;
  double overrun_deadline_ms = 0.0;
};

// [board]: the board the acceptance is for. Each stated key is a criterion (keys "board.<key>",
// in the verdict table before [acceptance]'s): a board that reports anything else FAILS it, and
// the host's models are always the stated arithmetic's, never the one the board reports.
struct BoardSpec {
  std::optional<drivers::FloatFormat> arithmetic;  // HELLO float_format the board must report
  std::optional<unsigned> board_id;                // HELLO board_id
  std::optional<std::uint32_t> firmware_min;       // HELLO fw_version at least (major << 16 | minor)
  std::string firmware_min_text;                   // as written, "1.2"
  // The board's CPU clock as the bench knows it (a crystal, not the board's word for it): HELLO
  // cpu_hz must agree within clock_tolerance (relative), and the CPU budget is computed from it.
  // rig.toml's board_clock_hz states it for a bench (pin_board_clock).
  std::optional<double> clock_hz;
  std::string clock_source;                        // "FILE:LINE" or rig.toml's
  double clock_tolerance = 1e-3;
  // The front end's range, +-full_scale in the signal unit: the source phase refuses a record that
  // leaves it, and the exam drives inputs close to it (order4-forms: 95 %).
  std::optional<double> full_scale;
};

// [exam]: what a run varies, drawn from its seed within the stated envelope (docs/scenarios.md,
// "A fresh exam"), so a board cannot pass by recognising the configuration it is always given.
// A range [lo, hi] is drawn uniformly, or log-uniformly when both ends are > 0 and `log` is set
// (r_over_q, p0).
struct ExamRange {
  double lo = 0.0, hi = 0.0;
  bool log = false;
};
struct ExamSpec {
  std::vector<drivers::FilterForm> forms;  // one is drawn; empty: [filter] form
  std::optional<ExamRange> r_over_q, p0;   // [filter] r_over_q (r_rule = "ratio"), p0
  std::optional<ExamRange> bias, trend, trend2;  // [source] bias, trend, trend2 (synthesized sources)
  int line = 0;
};

// What draw_exam() chose for one run (stored in the scenario text and printed).
struct ExamDraw {
  std::uint64_t seed = 0;
  std::string seed_source;  // "scenario" (fixed in the file), "--seed", "drawn"
  std::vector<std::pair<std::string, std::string>> values;  // key -> TOML value, e.g. {"filter.form", "\"arma\""}
};

// A limit on one metric: (metric, comparator, limits). The keys that limit one metric (e.g.
// tracking_gain_min and tracking_gain_max) make ONE criterion, so no limit can hide another.
struct Criterion {
  std::string metric;                 // a name in the metric registry
  Comparator comparator = Comparator::at_least;
  double lower = 0.0;                 // at_least, within: the lower limit; equal: the value
  double upper = 0.0;                 // at_most, within: the upper limit; equal: the value
  std::vector<std::string> keys;      // the acceptance keys that stated it
  int line = 0;                       // where it was stated (first key), for messages
};

struct Scenario {
  std::string name;
  std::string purpose;
  std::string reproduces;             // "paper-table2": the report sets Table 2 beside the figures; empty: none
  std::filesystem::path file;         // the file it came from
  std::string content;                // the file's exact text (stored with every run); command-line
                                      // overrides (apply_replay_override) add a trailing comment block
  std::string sha256;                 // of content
  SourceSpec source;
  std::vector<SignalSpec> signals;
  std::optional<DynamicsSpec> dynamics;
  FilterSpec filter;
  LinkSpec link;
  CalibrationSpec calibration;
  ScoringSpec scoring;
  BoardSpec board;
  std::optional<ExamSpec> exam;
  std::optional<ExamDraw> drawn;      // set by draw_exam()
  std::vector<Criterion> acceptance;  // [board]'s, then [acceptance]'s in the order the file states them
  std::vector<std::string> notes;     // "file:line: key: ..." for retired keys and a rate-fidelity waiver; printed, not fatal
  std::string rate_fidelity_waiver;   // [acceptance] rate_fidelity_waiver: why no rate bound (empty: none needed)
};

// `rig run --record FILE --column NAME --rate HZ --samples N`: a replay scenario's [source] from
// the command line. A relative `record` is relative to the current directory (a scenario's own
// `file` key is relative to the scenario's folder).
struct ReplayOverride {
  std::optional<std::filesystem::path> record;
  std::optional<std::string> column;
  std::optional<double> rate_hz;
  std::optional<std::size_t> samples;
  bool empty() const { return !record && !column && !rate_hz && !samples; }
};
// Applies `o` to a replay scenario and appends a comment block naming each override to the
// stored content (so the stored run says which record was replayed; sha256 follows). Throws
// rig::InputError naming the scenario file and the flag for a synthesized scenario, a rate <= 0
// or samples < 1.
void apply_replay_override(Scenario& scenario, const ReplayOverride& o);

// The run's seed and exam: `seed_override` (rig run --seed) wins, else the scenario's fixed seed,
// else a fresh one (std::random_device, 1 .. 2^53 - 1 so it is exact as a stored double). Then,
// when the scenario has an [exam], its parameters are drawn from that seed (a generator of its own,
// so the synthesized drift is the same as without the exam for the same seed). Appends a comment
// block naming the seed and every drawn value to `content` (sha256 follows), as
// apply_replay_override does, so the stored scenario says exactly what ran. Once per run.
void draw_exam(Scenario& scenario, std::optional<std::uint64_t> seed_override);

// The bench states the board's clock (rig.toml board_clock_hz): it replaces the scenario's
// [board] clock_hz and adds the board.clock_hz criterion when the scenario had none.
void pin_board_clock(Scenario& scenario, double clock_hz, const std::string& source);

// Loads and validates one scenario file. Throws rig::InputError (file, line, key, reason).
// `shared_dir` replaces a leading "$SHARED/" in replay paths.
// `record`: whether the replay record the scenario names is checked here (exists, readable,
// within its caps). `rig run --record FILE` defers it: the scenario's own record need not exist
// when another replaces it, and apply_replay_override checks FILE instead.
enum class RecordCheck { at_load, deferred };
Scenario load_scenario(const std::filesystem::path& file,
                       const std::filesystem::path& shared_dir = {}, RecordCheck record = RecordCheck::at_load);
Scenario parse_scenario(const std::string& text, const std::filesystem::path& file,
                        const std::filesystem::path& shared_dir = {}, RecordCheck record = RecordCheck::at_load);

// Scenario files under a directory (*.toml, sorted by name; not recursive), or the file itself.
std::vector<std::filesystem::path> expand_scenario_paths(const std::vector<std::filesystem::path>& args);

// "AR(p)", "MA(q)" or "ARMA(p,q)": how `fit` and `fit_candidates` write an order.
std::string arma_order_name(rig::analysis::ArmaOrder order);

// The text of a criterion's limits, e.g. ">= 0.9", "within [0.9, 1.1]", "== 0".
std::string limit_text(const Criterion& c);

}  // namespace rig::core
