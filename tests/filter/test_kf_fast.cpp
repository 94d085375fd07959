// The batch entry points (kf_<v>_run, kf_<v>_run_values, and the host runners built on them)
// against the original per-sample path (kf_<v>_step, kf_<v>_step_value), word for word and
// state field for state field: every form and n = 1..4, the double, IEEE single and C3x
// arithmetics, long runs cut into batches of many sizes, the covariance transient and the
// switch to the fast fixed-gain loop inside a batch, resets and reconfiguration mid-run, the
// trend term and the sample index wrapping at 2^32, saturation, underflow, inf/NaN, a step
// before configure, and the innovation fault. The cycle sum kf_<v>_run returns is checked
// against the per-step kf_<v>_cycles.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <random>
#include <string>
#include <type_traits>
#include <vector>

#include <gtest/gtest.h>

#include "kf_test_support.hpp"

namespace {

using dsp::filter::Form;

// The C API of one variant, so one test body serves all three host arithmetics.
#define KF_VARIANT_TRAITS(v)                                                                       \
  struct v##_variant {                                                                             \
    using state = kf_##v##_state;                                                                  \
    static constexpr const char* name = #v;                                                        \
    static int configure(state* s, const kf_config* c) { return kf_##v##_configure(s, c); }       \
    static void reset(state* s) { kf_##v##_reset(s); }                                             \
    static dsp_u32 step(state* s, dsp_u32 w) { return kf_##v##_step(s, w); }                       \
    static double step_value(state* s, double z) { return kf_##v##_step_value(s, z); }             \
    static dsp_u32 run(state* s, const dsp_u32* in, dsp_u32* out, dsp_u32 n) {                    \
      return kf_##v##_run(s, in, out, n);                                                          \
    }                                                                                              \
    static void run_values(state* s, const double* in, double* out, dsp_u32 n) {                   \
      kf_##v##_run_values(s, in, out, n);                                                          \
    }                                                                                              \
    static void run_words_values(state* s, const dsp_u32* in, double* out, dsp_u32 n) {            \
      kf_##v##_run_words_values(s, in, out, n);                                                    \
    }                                                                                              \
    static dsp_u32 cycles(const state* s) { return kf_##v##_cycles(s); }                           \
    static int fixed_gain(const state* s) { return kf_##v##_fixed_gain(s); }                       \
  };
KF_VARIANT_TRAITS(dbl)
KF_VARIANT_TRAITS(f32)
KF_VARIANT_TRAITS(c3x)
#undef KF_VARIANT_TRAITS

template <class T>
bool same_bits(const T& a, const T& b) {
  return std::memcmp(&a, &b, sizeof(T)) == 0;
}

// Every field of the state, bit for bit (doubles too: -0 and NaN payloads count).
template <class S>
::testing::AssertionResult same_state(const S& a, const S& b) {
#define KF_FIELD(f) \
  if (!same_bits(a.f, b.f)) return ::testing::AssertionFailure() << "state field " #f " differs";
  KF_FIELD(configured) KF_FIELD(form) KF_FIELD(n) KF_FIELD(phi) KF_FIELD(qm) KF_FIELD(r) KF_FIELD(p0)
  KF_FIELD(bias) KF_FIELD(trend1) KF_FIELD(trend2) KF_FIELD(dt) KF_FIELD(x) KF_FIELD(P) KF_FIELD(k)
  KF_FIELD(index) KF_FIELD(p_fixed) KF_FIELD(faults) KF_FIELD(cycles)
#undef KF_FIELD
  return ::testing::AssertionSuccess();
}

// Batch sizes cycled through: single samples, odd sizes, the link's 128, large blocks.
constexpr dsp_u32 kBatches[] = {1, 2, 3, 5, 8, 13, 128, 1, 1000, 4093, 17, 65536, 7, 30011};

// A value written into a state field, in the variant's own representation.
void set_mem(double& m, double v) { m = v; }
void set_mem(float& m, double v) {  // beyond the float range: infinity (a cast would be undefined)
  constexpr float inf = std::numeric_limits<float>::infinity();
  m = std::fabs(v) > std::numeric_limits<float>::max() ? (v > 0 ? inf : -inf) : static_cast<float>(v);
}
void set_mem(dsp_u32& m, double v) { m = c3x_from_double(v); }

// What happens at a sample position during a run (applied to both states alike).
struct Event {
  std::size_t at;
  enum Kind { reset, reconfigure, set_index, set_dt } kind;
  kf_config config{};   // reconfigure
  dsp_u32 index = 0;    // set_index: the sample index (the t of the trend) jumps there
  double dt = 0;        // set_dt: a sample period no configuration can give (the double's range)
};

struct Summary {
  std::size_t fixed_gain_samples = 0;  // samples run while the gain was fixed (the fast loop)
  dsp_u32 faults_seen = 0;             // OR of the faults after every batch
};

template <class V>
void apply(const Event& e, typename V::state* s) {
  if (e.kind == Event::reset) V::reset(s);
  if (e.kind == Event::reconfigure) {
    ASSERT_EQ(V::configure(s, &e.config), KF_OK);
  }
  if (e.kind == Event::set_index) s->index = e.index;
  if (e.kind == Event::set_dt) set_mem(s->dt, e.dt);
}

// Runs `in` twice: per sample through the original path (V::step for words, V::step_value for
// values or for the words' exact values), and in batches through V::run / V::run_values /
// V::run_words_values; compares every output (words, or doubles bit for bit), the whole state
// after every batch and, for words, the returned cycle sum and the last cycles.
// in_place: the batch run overwrites its input array (words).
template <class V, class In, class Out>
Summary compare(const kf_config& cfg, const std::vector<In>& in, const std::vector<Event>& events,
                bool configured = true, bool in_place = false) {
  constexpr bool words = std::is_same_v<Out, std::uint32_t>;
  constexpr bool word_input = std::is_same_v<In, std::uint32_t>;
  typename V::state ref{}, fast{};
  if (configured) {
    EXPECT_EQ(V::configure(&ref, &cfg), KF_OK);
    EXPECT_EQ(V::configure(&fast, &cfg), KF_OK);
  }
  std::vector<Out> want(in.size()), got(in.size());
  std::vector<In> input = in;
  std::vector<dsp_u32> want_cycles(in.size());
  Summary sum;
  std::size_t ev = 0, i = 0, b = 0;
  while (i < in.size()) {
    while (ev < events.size() && events[ev].at == i) {
      apply<V>(events[ev], &ref);
      apply<V>(events[ev], &fast);
      ++ev;
    }
    std::size_t end = std::min(in.size(), i + kBatches[(words ? b : word_input ? 3 * b : 5 * b) % std::size(kBatches)]);
    ++b;
    if (ev < events.size()) end = std::min(end, events[ev].at);
    const bool fixed_before = V::fixed_gain(&fast) != 0;
    dsp_u32 cycle_sum = 0;
    for (std::size_t j = i; j < end; ++j) {
      if (V::fixed_gain(&ref)) ++sum.fixed_gain_samples;
      if constexpr (words) {
        want[j] = V::step(&ref, in[j]);
      } else if constexpr (word_input) {
        want[j] = V::step_value(&ref, c3x_to_double(in[j]));
      } else {
        want[j] = V::step_value(&ref, in[j]);
      }
      want_cycles[j] = V::cycles(&ref);
      cycle_sum = (cycle_sum + want_cycles[j]) & DSP_U32_MASK;
    }
    const dsp_u32 n = static_cast<dsp_u32>(end - i);
    dsp_u32 run_sum = 0;
    if constexpr (words) {
      if (in_place) {
        run_sum = V::run(&fast, input.data() + i, input.data() + i, n);
        std::copy(input.begin() + static_cast<std::ptrdiff_t>(i), input.begin() + static_cast<std::ptrdiff_t>(end),
                  got.begin() + static_cast<std::ptrdiff_t>(i));
      } else {
        run_sum = V::run(&fast, input.data() + i, got.data() + i, n);
      }
    } else if constexpr (word_input) {
      V::run_words_values(&fast, input.data() + i, got.data() + i, n);
    } else {
      V::run_values(&fast, input.data() + i, got.data() + i, n);
    }
    for (std::size_t j = i; j < end; ++j) {
      if (!same_bits(got[j], want[j])) {
        ADD_FAILURE() << V::name << ": output " << j << " differs: run " << got[j] << ", step " << want[j]
                      << " (batch " << i << ".." << end << ", fixed gain before it " << fixed_before << ")";
        return sum;
      }
    }
    if constexpr (words) {
      EXPECT_EQ(run_sum, cycle_sum) << V::name << ": batch " << i << ".." << end;
      EXPECT_EQ(V::cycles(&fast), want_cycles[end - 1]) << V::name << ": batch " << i << ".." << end;
    }
    const auto same = same_state(fast, ref);
    if (!same) {
      ADD_FAILURE() << V::name << ": after batch " << i << ".." << end << ": " << same.message();
      return sum;
    }
    sum.faults_seen |= ref.faults;
    i = end;
  }
  return sum;
}

// Words in and out, and (unless in_place) words in, values out on the same input.
template <class V>
Summary compare_words(const kf_config& cfg, const std::vector<std::uint32_t>& in, const std::vector<Event>& events,
                      bool configured = true, bool in_place = false) {
  if (!in_place) compare<V, std::uint32_t, double>(cfg, in, events, configured);
  return compare<V, std::uint32_t, std::uint32_t>(cfg, in, events, configured, in_place);
}

template <class V>
Summary compare_values(const kf_config& cfg, const std::vector<double>& in, const std::vector<Event>& events) {
  return compare<V, double, double>(cfg, in, events);
}

struct Case {
  std::string name;
  kf_config config;
};

dsp::filter::ModelCoefficients model(Form form, std::vector<double> phi, std::vector<double> theta) {
  dsp::filter::ModelCoefficients m;
  m.form = form;
  m.phi = std::move(phi);
  m.theta = std::move(theta);
  m.sigma2 = 4e-7;
  m.r = 10 * m.sigma2;
  m.bias = 2.4899;
  m.trend1_per_s = 1e-3;
  m.trend2_per_s2 = -2e-6;
  m.dt_s = 0.01;
  return m;
}

// Every form with n = 1..4, with bias and both trend terms.
std::vector<Case> designed_cases() {
  std::vector<Case> cases;
  const std::vector<std::vector<double>> phis = {{0.9}, {1.023, -0.042}, {0.5, 0.2, 0.1}, {0.4, 0.2, 0.1, 0.05}};
  const std::vector<std::vector<double>> thetas = {{}, {-0.6}, {0.3, 0.2}, {0.3, 0.2, 0.1}};
  for (Form form : {Form::paper, Form::arma, Form::steady}) {
    for (std::size_t n = 1; n <= 4; ++n) {
      const char* fname = form == Form::paper ? "paper" : form == Form::arma ? "arma" : "steady";
      const auto m = model(form, phis[n - 1], form == Form::paper ? std::vector<double>{} : thetas[n - 1]);
      cases.push_back({std::string(fname) + " n=" + std::to_string(n), dsp::filter::design_filter(m).config});
    }
  }
  return cases;
}

// The paper model's series with the bias and the trends of model(), as board input words.
std::vector<std::uint32_t> drift_words(std::size_t n, std::uint64_t seed) {
  const auto x = kf_test::arma_series({1.023, -0.042}, {-0.997}, 4e-7, n, seed);
  std::vector<double> z(n);
  for (std::size_t k = 0; k < n; ++k) {
    const double t = 0.01 * static_cast<double>(k);
    z[k] = x[k] + 2.4899 + 1e-3 * t - 2e-6 * t * t;
  }
  return kf_test::to_words(z);
}

template <class V>
class KfFast : public ::testing::Test {};
using Variants = ::testing::Types<dbl_variant, f32_variant, c3x_variant>;
class VariantName {
 public:
  template <class V>
  static std::string GetName(int) {
    return V::name;
  }
};
TYPED_TEST_SUITE(KfFast, Variants, VariantName);

// Long runs of every form: the transient, the fixed-gain phase, a reset and a reconfiguration
// to another model in the middle.
TYPED_TEST(KfFast, EveryFormMatchesPerSampleStep) {
  using V = TypeParam;
  const auto cases = designed_cases();
  const auto words = drift_words(24000, 7);
  const auto values = kf_test::to_values(words);
  std::size_t fixed_words = 0, fixed_values = 0;
  for (std::size_t c = 0; c < cases.size(); ++c) {
    SCOPED_TRACE(std::string(V::name) + " " + cases[c].name);
    const kf_config& other = cases[(c + 5) % cases.size()].config;
    const std::vector<Event> events = {{8000, Event::reset}, {8001, Event::reset},
                                       {16000, Event::reconfigure, other}};
    const Summary w = compare_words<V>(cases[c].config, words, events);
    EXPECT_GT(w.fixed_gain_samples, 0u);
    EXPECT_EQ(w.faults_seen, 0u);
    const Summary v = compare_values<V>(cases[c].config, values, events);
    EXPECT_GT(v.fixed_gain_samples, 0u);
    fixed_words += w.fixed_gain_samples;
    fixed_values += v.fixed_gain_samples;
  }
  // The fast loop carried most of the samples. (Not all cases reach a fixed point: the C3x
  // ARMA n=4 covariance ends in a rounding limit cycle and keeps updating until the
  // reconfiguration at sample 16000.)
  EXPECT_GT(fixed_words, cases.size() * words.size() * 3 / 4);
  EXPECT_GT(fixed_values, cases.size() * values.size() * 3 / 4);
}

// The paper filter over a long record, in place (the output overwrites the input array).
TYPED_TEST(KfFast, PaperFilterLongRunInPlace) {
  using V = TypeParam;
  dsp::filter::ModelCoefficients m = kf_test::paper_model(Form::paper, 10.0);
  m.bias = 2.4899;
  const kf_config cfg = dsp::filter::design_filter(m).config;
  const auto words = drift_words(400000, 11);
  const Summary s = compare_words<V>(cfg, words, {{123457, Event::reset}}, true, true);
  EXPECT_GT(s.fixed_gain_samples, 399000u);
}

// The trend term near and across the wrap of the 32-bit sample index (t = FLOAT(index) dt
// returns to 0; IEEE single rounds FLOAT(index) there), and a long dt that makes t large.
TYPED_TEST(KfFast, TrendAcrossTheIndexWrap) {
  using V = TypeParam;
  const auto cases = designed_cases();
  const auto words = drift_words(40000, 3);
  for (const Case& c : {cases[1], cases[5], cases[11]}) {
    SCOPED_TRACE(std::string(V::name) + " " + c.name);
    std::vector<Event> events = {{0, Event::set_index, {}, 0xFFFFB000u},        // wraps at sample 20480
                                 {30000, Event::set_index, {}, 0x7FFFFFF0u}};  // 2^31: FLOAT's sign bit
    compare_words<V>(c.config, words, events);
    kf_config long_dt = c.config;
    long_dt.dt_word = c3x_from_double(3.0e4);
    long_dt.trend2_word = c3x_from_double(1e-12);
    events[0].at = 100;
    compare_words<V>(long_dt, words, events);
  }
}

// Without trend terms the double fast loop computes m once (kf_fast.cpp, trend_is_constant); that
// is exact only while t = index dt stays finite. Periods on both sides of that limit, the index
// jumping near 2^31 and 2^32, and periods whose t overflows in the middle of a batch (a batch's
// first step is the per-sample one, so an overflow at a batch start alone would not tell the
// loops apart); a zero bias word with stray mantissa bits. The same runs for IEEE single (t
// overflowing float) and the C3x (MPYF(FLOAT(index), dt) saturating from dt exponent 96 on).
TYPED_TEST(KfFast, ConstantTrendLimits) {
  using V = TypeParam;
  const auto words = drift_words(20000, 13);
  const std::vector<Event> jumps = {{4000, Event::set_index, {}, 0x7FFFF000u},
                                    {12000, Event::set_index, {}, 0xFFFFE000u}};
  dsp_u32 faults = 0;
  const auto run = [&](kf_config cfg, const std::vector<Event>& events) {
    cfg.trend1_word = cfg.trend2_word = C3X_WORD_ZERO;
    faults |= compare_words<V>(cfg, words, events).faults_seen;
  };
  for (std::size_t c : {1u, 5u, 9u}) {
    for (double dt : {0.0, 0.01, std::ldexp(1.0, 90), std::ldexp(1.99, 95), std::ldexp(1.0, 96),
                      std::ldexp(1.0, 100), std::ldexp(1.0, 127)}) {
      for (std::uint32_t bias : {c3x_from_double(2.4899), 0x80ABCDEFu}) {
        SCOPED_TRACE(std::string(V::name) + " case " + std::to_string(c) + " dt " + std::to_string(dt));
        kf_config cfg = designed_cases()[c].config;
        cfg.dt_word = c3x_from_double(dt);
        cfg.bias_word = bias;
        run(cfg, jumps);
      }
    }
  }
  const kf_config paper = designed_cases()[1].config;
  // t overflows about 3000 samples after the index jump to 0x7FFFF000
  const double k_over = 2147479552.0 + 3000.0;
  kf_config cfg = paper;
  cfg.dt_word = c3x_from_double(std::numeric_limits<float>::max() / k_over);  // IEEE single t
  run(cfg, jumps);
  std::vector<Event> huge_dt = jumps;  // a double t cannot overflow with a C3x dt; a state's dt can be larger
  huge_dt.insert(huge_dt.begin(), Event{0, Event::set_dt, {}, 0, std::numeric_limits<double>::max() / k_over});
  run(paper, huge_dt);
  // C3x: FLOAT(k) * 1.5 2^96 saturates from k = 2^32 / 1.5 = 0xAAAAAAAB, 2731 samples after the jump
  cfg.dt_word = c3x_from_double(std::ldexp(1.5, 96));
  run(cfg, {{4000, Event::set_index, {}, 0xAAAAA000u}});
  // the limits were exercised on both sides
  EXPECT_NE(faults & (std::string(V::name) == "c3x" ? KF_FAULT_OVERFLOW : KF_FAULT_NONFINITE), 0u);
}

// Inputs anywhere in the C3x range (random words: every exponent, the most negative word that
// IEEE single cannot hold, zero words with stray mantissa bits) and an unstable hand-made model
// whose state overflows: saturation and underflow (C3x), inf and NaN (IEEE), in the fixed-gain
// phase and in the covariance phase.
TYPED_TEST(KfFast, FaultsMatch) {
  using V = TypeParam;
  std::mt19937_64 gen(2026);
  std::vector<std::uint32_t> wild(30000);
  for (auto& w : wild) w = static_cast<std::uint32_t>(gen());
  for (std::size_t k = 0; k < wild.size(); k += 97) wild[k] = C3X_WORD_MOST_NEG;
  for (std::size_t k = 50; k < wild.size(); k += 89) wild[k] = 0x80000000u | static_cast<std::uint32_t>(gen() & 0xFFFFFFu);
  dsp_u32 faults = 0;
  for (const Case& c : designed_cases()) {
    SCOPED_TRACE(std::string(V::name) + " " + c.name + " on random words");
    faults |= compare_words<V>(c.config, wild, {{15000, Event::reset}}).faults_seen;
  }

  // x grows by 1.9 (1 - K) per sample until it overflows
  kf_config unstable = designed_cases()[9].config;  // steady n=2
  unstable.phi_word[0] = c3x_from_double(1.9);
  unstable.phi_word[1] = C3X_WORD_ZERO;
  unstable.gain_word[0] = c3x_from_double(1e-3);
  unstable.gain_word[1] = c3x_from_double(1e-3);
  const auto words = drift_words(5000, 5);
  faults |= compare_words<V>(unstable, words, {{2500, Event::reset}}).faults_seen;
  kf_config unstable_paper = unstable;
  unstable_paper.form = KF_FORM_PAPER;
  faults |= compare_words<V>(unstable_paper, words, {}).faults_seen;

  // tiny inputs (exponent -127) with no bias: products flush to zero (C3x UF), IEEE single
  // holds them as denormals
  std::vector<std::uint32_t> tiny(20000);
  for (auto& w : tiny) w = 0x81000000u | static_cast<std::uint32_t>(gen() & 0xFFFFFFu);
  for (std::size_t c : {1u, 5u, 9u}) {
    kf_config no_bias = designed_cases()[c].config;
    no_bias.bias_word = no_bias.trend1_word = no_bias.trend2_word = C3X_WORD_ZERO;
    faults |= compare_words<V>(no_bias, tiny, {{7000, Event::reset}}).faults_seen;
  }

  if (std::string(V::name) == "c3x") {
    EXPECT_NE(faults & KF_FAULT_OVERFLOW, 0u);
    EXPECT_NE(faults & KF_FAULT_UNDERFLOW, 0u);
  } else {
    EXPECT_NE(faults & KF_FAULT_NONFINITE, 0u);
  }

  // values with inf and NaN among them
  std::vector<double> values = kf_test::to_values(words);
  values[3000] = std::numeric_limits<double>::infinity();
  values[4000] = std::numeric_limits<double>::quiet_NaN();
  const Summary v = compare_values<V>(designed_cases()[1].config, values, {{3500, Event::reset}});
  if (std::string(V::name) != "c3x") {
    EXPECT_NE(v.faults_seen & KF_FAULT_NONFINITE, 0u);
  }
}

// A run before configure: output 0 and the NOT_CONFIGURED fault, as kf_<v>_step.
TYPED_TEST(KfFast, NotConfigured) {
  using V = TypeParam;
  const auto words = drift_words(300, 1);
  const Summary s = compare_words<V>(kf_config{}, words, {}, false);
  EXPECT_EQ(s.faults_seen, static_cast<dsp_u32>(KF_FAULT_NOT_CONFIGURED));
  EXPECT_EQ(s.fixed_gain_samples, 0u);
}

// A covariance made indefinite by hand: S <= 0, the update is skipped (INNOVATION fault).

TYPED_TEST(KfFast, InnovationFault) {
  using V = TypeParam;
  const kf_config cfg = designed_cases()[1].config;  // paper n=2
  typename V::state ref{};
  ASSERT_EQ(V::configure(&ref, &cfg), KF_OK);
  const double p = -10.0 * c3x_to_double(cfg.r_word);  // configure() refuses p0 <= 0
  set_mem(ref.P[0][0], p);
  set_mem(ref.P[1][1], p);
  typename V::state fast = ref;
  const auto words = drift_words(2000, 9);
  std::vector<std::uint32_t> want(words.size()), got(words.size());
  for (std::size_t i = 0; i < words.size(); ++i) want[i] = V::step(&ref, words[i]);
  V::run(&fast, words.data(), got.data(), static_cast<dsp_u32>(words.size()));
  EXPECT_EQ(got, want);
  EXPECT_TRUE(same_state(fast, ref));
  EXPECT_NE(ref.faults & KF_FAULT_INNOVATION, 0u);
}

// The host runners (ReferenceFilter::run, ModelledFilter::run) against their own step().
TEST(KfFastHost, RunnersMatchTheirStep) {
  const auto cases = designed_cases();
  for (std::size_t ci = 0; ci < cases.size(); ++ci) {
    const Case& c = cases[ci];
    SCOPED_TRACE(c.name);
    // long enough for the paper and steady n=2 filters to cross ModelledFilter's 2^16 blocks
    const auto words = drift_words(ci == 1 || ci == 9 ? 150000 : 20000, 17);
    const std::size_t split = words.size() == 150000 ? 70000 : 10000;
    dsp::filter::ReferenceFilter ref_run(c.config), ref_step(c.config);
    const std::vector<double> got = ref_run.run(words);
    for (std::size_t i = 0; i < words.size(); ++i) {
      const double want = ref_step.step(words[i]);
      ASSERT_TRUE(same_bits(got[i], want)) << got[i] << " vs " << want << ", reference sample " << i;
    }
    for (auto arith : {dsp::filter::Arithmetic::c3x, dsp::filter::Arithmetic::ieee32}) {
      dsp::filter::ModelledFilter run(c.config, arith), step(c.config, arith);
      // two calls: the second starts in the fixed-gain phase
      std::vector<std::uint32_t> out = run.run(std::span(words).first(split));
      const auto rest = run.run(std::span(words).subspan(split));
      out.insert(out.end(), rest.begin(), rest.end());
      for (std::size_t i = 0; i < words.size(); ++i) ASSERT_EQ(out[i], step.step(words[i])) << "modelled sample " << i;
      EXPECT_EQ(run.last_cycles(), step.last_cycles());
      EXPECT_EQ(run.max_cycles(), step.max_cycles());
      EXPECT_EQ(run.total_cycles(), step.total_cycles());
      EXPECT_EQ(run.faults(), step.faults());
      const kf_snapshot a = run.snapshot(), b = step.snapshot();
      EXPECT_EQ(std::memcmp(&a, &b, sizeof a), 0);
    }
  }
}

}  // namespace
