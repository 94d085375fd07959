// The measurement model: every metric a run can produce is declared here once, with its unit (as
// a function of the scenario's signal unit), a one-line definition, how and on which part of the
// record it is computed, its group, whether it can be judged, and the acceptance keys that limit
// it. The scenario loader takes its acceptance keys from this registry, the score phase refuses a
// metric that is not in it, and docs/metrics.md is generated from it (`rig metrics --markdown`;
// tests/core/test_metric_registry.cpp fails when the two disagree). The model follows OpenHTF's
// measurements: name, units, validators, outcome, marginal.
//
// Adding a metric: one entry in metric_registry.cpp, and its computation in the score phase
// (rig/core/phase_score.cpp).
#pragma once

#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace rig::core {

enum class MetricGroup { conformance, noise, dynamics, health, link, model };
std::string_view to_string(MetricGroup g) noexcept;

// The part of the record a metric is computed on (docs/metrics.md, "Segments").
enum class Segment {
  whole,        // every sample the board filtered (conformance: the board against its models)
  calibration,  // the calibration segment: where bias, trend, model, Q and R are estimated
  scored,       // the scored segment
  quiet,        // the scored segment without rate signals and their settling margins
  signal,       // the scored segment from the first rate signal on
  stream,       // the link and the board during the stream, not a sample statistic
  design,       // the configured filter design, closed form: no sample involved
};
std::string_view to_string(Segment s) noexcept;

// How a metric's unit follows from the scenario's signal unit u (`[source] unit`, "deg/s" by
// default). unit_for() gives the text and the factor a value in the base unit is multiplied by.
enum class UnitRule {
  one,                 // dimensionless: "1"
  signal,              // u
  signal_squared,      // u^2, e.g. (deg/s)^2
  angle_random_walk,   // u = A/s: A/sqrt(h) (x 60); u = A/h: A/sqrt(h) (/ 60); else u*sqrt(s)
  seconds, hertz, degrees, cycles, samples, resets, restarts, frames, events, fields, samples_per_second,
  milliseconds, nats, bitmask,
};
struct Unit {
  std::string text;
  double scale = 1.0;  // value in this unit = scale x value in the base unit (u*sqrt(s) for ARW)
};
Unit unit_for(UnitRule rule, std::string_view signal_unit);
// The rule written with "u" for the signal unit, for documentation ("u^2", "A/sqrt(h)").
std::string_view unit_rule_text(UnitRule rule) noexcept;
inline constexpr const char* kDefaultSignalUnit = "deg/s";

// How a criterion compares: >= lower, <= upper, lower <= value <= upper, == value.
enum class Comparator { at_least, at_most, within, equal };
std::string_view to_string(Comparator c) noexcept;  // ">=", "<=", "within", "=="

// Which bound an acceptance key sets. A metric limited by its lower and its upper key at once is
// one `within` criterion; an `equal` key stands alone.
enum class Bound { lower, upper, equal };

struct AcceptanceKey {
  std::string_view key;  // e.g. "tracking_gain_min"
  Bound bound;
};

// What a metric needs from the scenario's source to be measured at all: the truth, which only a
// synthesized source has. (A metric computed on Segment::signal needs a rate signal in the
// record.) The scenario loader refuses a criterion on a metric the scenario cannot produce, so no
// criterion is bound to fail.
enum class Needs { nothing, truth };
std::string_view to_string(Needs n) noexcept;  // "", "a synthesized source (the truth)"

struct MetricDef {
  std::string_view name;
  MetricGroup group;
  UnitRule unit;
  Segment segment;
  std::string_view definition;   // one line: what it is
  std::string_view computation;  // how it is computed
  std::vector<AcceptanceKey> keys;  // empty: informational only
  // Marginal band: a passing value within this fraction of a limit (of the band's width for
  // `within`) is reported "marginal". 0: none (exact criteria such as counts of zero).
  double marginal_fraction = 0.0;
  bool limit_non_negative = true;  // the scenario's limit must be >= 0
  Needs needs = Needs::nothing;
  // A metric a scenario judges by stating a fact rather than a limit: "[board] arithmetic" (the
  // criterion is "board.arithmetic", the metric must be 0). Empty for the others.
  std::string_view pinned_by = {};
  bool judged() const noexcept { return !keys.empty() || !pinned_by.empty(); }
};

const std::vector<MetricDef>& metric_registry();
const MetricDef* find_metric(std::string_view name) noexcept;

struct KeyRef {
  const MetricDef* metric = nullptr;
  Bound bound = Bound::lower;
};
std::optional<KeyRef> find_acceptance_key(std::string_view key) noexcept;

// Acceptance keys that no longer limit anything, with what to use instead. A scenario that states
// one that `still_loads` loads with a printed note (link_errors_max: today's runs abort when the
// stream loses data, so the figure it limited was the constant 0); any other is a load error, so
// a scenario never loses a criterion it relied on without being told (the tracking_* figures: their
// delay read 0).
struct RetiredKey {
  std::string_view key;
  std::string_view note;
  bool still_loads = false;
};
const std::vector<RetiredKey>& retired_acceptance_keys();

// Rate fidelity (issue #19): a noise criterion (variance reduction, mean preservation, the Allan
// ratios) is passed as well by a filter that blocks the rate: one with DC gain 0.01 lowers the
// variance 3000x and keeps the mean, since the board adds the calibration's bias back. A scenario
// that states a criterion on a `guarded` metric must also state every companion that applies to
// it (a lower bound > 0 on the DC gain, and on the bandwidth where it states a [dynamics] test
// signal), or give its reason in `[acceptance] rate_fidelity_waiver`; the scenario loader refuses
// it otherwise. Data, so that docs/metrics.md lists it (generated).
struct RateCompanion {
  bool with_dynamics;     // required of a scenario with (true) or without (false) a [dynamics] test signal
  std::string_view key;   // the acceptance key, a lower bound, that must be stated with a limit > 0
  std::string_view what;  // what it bounds, in words
};
struct RateFidelityRule {
  std::vector<std::string_view> guarded;  // metric names: a criterion on one needs the companions
  std::vector<RateCompanion> companions;
  std::string_view waiver_key;            // in [acceptance]: a non-empty reason
};
const RateFidelityRule& rate_fidelity_rule();

// The generated part of docs/metrics.md, for signal unit `signal_unit` in the unit column.
std::string metrics_markdown();

}  // namespace rig::core
