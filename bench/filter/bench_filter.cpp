// Per-sample speed of the filter core on the paper filter (R/Q = 10, bias 2.4899), 1e6 samples of
// a synthesized paper-model series per iteration. Every iteration resets the filter and runs the
// whole series, so the covariance transient (about 30-60 full steps before the exact fixed-point
// skip) is included; the rest is the steady (fixed-gain) phase.
//
// The yardstick is BM_Yardstick_SteadyGainLoop: the same 2-state filter written as the plainest
// double loop with the steady-state gain (no de-trend by sample index, no fault checks, nothing
// stored but the output). After the benchmarks the program prints every benchmark's rate beside
// the yardstick's and the targets (docs/performance.md, "Filter"). The *_PerSample rows are the
// original per-sample entry points (kf_<v>_step / kf_<v>_step_value), the "before" figures.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <map>
#include <random>
#include <string>
#include <vector>

#include <benchmark/benchmark.h>

#include "c3x_float.h"
#include "kf_host.hpp"

namespace {

constexpr std::size_t kSamples = 1'000'000;

struct Data {
  kf_config config{};
  dsp::filter::FilterDesign design;
  std::vector<double> values;
  std::vector<std::uint32_t> words;
};

const Data& data() {
  static const Data d = [] {
    Data out;
    dsp::filter::ModelCoefficients m;
    m.form = dsp::filter::Form::paper;
    m.phi = {1.023, -0.042};
    m.theta = {-0.997};
    m.sigma2 = 4e-7;
    m.r = 10 * m.sigma2;
    m.bias = 2.4899;
    m.dt_s = 0.01;
    out.design = dsp::filter::design_filter(m);
    out.config = out.design.config;
    std::mt19937_64 gen(1);
    std::normal_distribution<double> nd(0.0, std::sqrt(m.sigma2));
    double x1 = 0, x2 = 0, a1 = 0;
    for (std::size_t k = 0; k < kSamples; ++k) {
      const double a = nd(gen);
      const double x = 1.023 * x1 - 0.042 * x2 + a - 0.997 * a1;
      x2 = x1;
      x1 = x;
      a1 = a;
      out.words.push_back(c3x_from_double(x + m.bias));
      out.values.push_back(c3x_to_double(out.words.back()));
    }
    return out;
  }();
  return d;
}

void set_items(benchmark::State& st) {
  st.SetItemsProcessed(static_cast<std::int64_t>(st.iterations()) * static_cast<std::int64_t>(kSamples));
}

// The yardstick: x = T x + K (z - bias - x_p[0]), companion T, steady gain, double.
void BM_Yardstick_SteadyGainLoop(benchmark::State& st) {
  const Data& d = data();
  const double phi0 = c3x_to_double(d.config.phi_word[0]), phi1 = c3x_to_double(d.config.phi_word[1]);
  const double k0 = d.design.gain(0), k1 = d.design.gain(1), bias = c3x_to_double(d.config.bias_word);
  std::vector<double> out(kSamples);
  for (auto _ : st) {
    double x0 = 0, x1 = 0;
    for (std::size_t i = 0; i < kSamples; ++i) {
      const double xp0 = phi0 * x0 + phi1 * x1;
      const double innov = (d.values[i] - bias) - xp0;
      x1 = x0 + k1 * innov;
      x0 = xp0 + k0 * innov;
      out[i] = x0 + bias;
    }
    benchmark::DoNotOptimize(out.data());
    benchmark::ClobberMemory();
  }
  set_items(st);
}
BENCHMARK(BM_Yardstick_SteadyGainLoop)->Unit(benchmark::kMillisecond);

// The double reference, values in and out (kf_dbl_run_values: the batch entry).
void BM_DoubleReference_Values(benchmark::State& st) {
  const Data& d = data();
  kf_dbl_state s{};
  kf_dbl_configure(&s, &d.config);
  std::vector<double> out(kSamples);
  for (auto _ : st) {
    kf_dbl_reset(&s);
    kf_dbl_run_values(&s, d.values.data(), out.data(), kSamples);
    benchmark::DoNotOptimize(out.data());
    benchmark::ClobberMemory();
  }
  set_items(st);
}
BENCHMARK(BM_DoubleReference_Values)->Unit(benchmark::kMillisecond);

// ReferenceFilter::run over C3x words (what the rig calls), into a reused buffer ...
void BM_DoubleReference_Words(benchmark::State& st) {
  const Data& d = data();
  dsp::filter::ReferenceFilter ref(d.config);
  std::vector<double> out(kSamples);
  for (auto _ : st) {
    ref.reset();
    ref.run(d.words, out);
    benchmark::DoNotOptimize(out.data());
    benchmark::ClobberMemory();
  }
  set_items(st);
}
BENCHMARK(BM_DoubleReference_Words)->Unit(benchmark::kMillisecond);

// ... and returning a fresh vector (its 8 MB are page-faulted in on every iteration).
void BM_DoubleReference_WordsToVector(benchmark::State& st) {
  const Data& d = data();
  dsp::filter::ReferenceFilter ref(d.config);
  for (auto _ : st) {
    ref.reset();
    auto y = ref.run(d.words);
    benchmark::DoNotOptimize(y.data());
  }
  set_items(st);
}
BENCHMARK(BM_DoubleReference_WordsToVector)->Unit(benchmark::kMillisecond);

void BM_DoubleReference_PerSample(benchmark::State& st) {  // kf_dbl_step_value per sample (before)
  const Data& d = data();
  kf_dbl_state s{};
  kf_dbl_configure(&s, &d.config);
  for (auto _ : st) {
    kf_dbl_reset(&s);
    double acc = 0;
    for (double z : d.values) acc += kf_dbl_step_value(&s, z);
    benchmark::DoNotOptimize(acc);
  }
  set_items(st);
}
BENCHMARK(BM_DoubleReference_PerSample)->Unit(benchmark::kMillisecond);

// A modelled variant over the words: in batches (kf_<v>_run) or sample by sample (kf_<v>_step).
template <typename State, int (*Configure)(State*, const kf_config*), void (*Reset)(State*),
          dsp_u32 (*Run)(State*, const dsp_u32*, dsp_u32*, dsp_u32)>
void words_batch(benchmark::State& st) {
  const Data& d = data();
  State s{};
  Configure(&s, &d.config);
  std::vector<std::uint32_t> out(kSamples);
  dsp_u32 cycles = 0;
  for (auto _ : st) {
    Reset(&s);
    cycles += Run(&s, d.words.data(), out.data(), kSamples);
    benchmark::DoNotOptimize(out.data());
    benchmark::ClobberMemory();
  }
  benchmark::DoNotOptimize(cycles);
  set_items(st);
}
template <typename State, int (*Configure)(State*, const kf_config*), void (*Reset)(State*),
          dsp_u32 (*Step)(State*, dsp_u32)>
void words_per_sample(benchmark::State& st) {
  const Data& d = data();
  State s{};
  Configure(&s, &d.config);
  for (auto _ : st) {
    Reset(&s);
    std::uint32_t acc = 0;
    for (std::uint32_t w : d.words) acc ^= Step(&s, w);
    benchmark::DoNotOptimize(acc);
  }
  set_items(st);
}

// The C3x model (kf_c3x_run is what the emulator's step_batch calls).
void BM_C3xModelled(benchmark::State& st) {
  words_batch<kf_c3x_state, kf_c3x_configure, kf_c3x_reset, kf_c3x_run>(st);
}
BENCHMARK(BM_C3xModelled)->Unit(benchmark::kMillisecond);

void BM_C3xModelled_Runner(benchmark::State& st) {  // ModelledFilter::run (the rig's comparison)
  const Data& d = data();
  dsp::filter::ModelledFilter board(d.config);
  for (auto _ : st) {
    board.reset();
    auto y = board.run(d.words);
    benchmark::DoNotOptimize(y.data());
  }
  set_items(st);
}
BENCHMARK(BM_C3xModelled_Runner)->Unit(benchmark::kMillisecond);

void BM_C3xModelled_PerSample(benchmark::State& st) {  // kf_c3x_step per sample (before)
  words_per_sample<kf_c3x_state, kf_c3x_configure, kf_c3x_reset, kf_c3x_step>(st);
}
BENCHMARK(BM_C3xModelled_PerSample)->Unit(benchmark::kMillisecond);

void BM_Ieee32Modelled(benchmark::State& st) {
  words_batch<kf_f32_state, kf_f32_configure, kf_f32_reset, kf_f32_run>(st);
}
BENCHMARK(BM_Ieee32Modelled)->Unit(benchmark::kMillisecond);

void BM_Ieee32Modelled_PerSample(benchmark::State& st) {
  words_per_sample<kf_f32_state, kf_f32_configure, kf_f32_reset, kf_f32_step>(st);
}
BENCHMARK(BM_Ieee32Modelled_PerSample)->Unit(benchmark::kMillisecond);

// The covariance phase only: reset every 16 samples (the paper filter needs ~30-60 to converge).
template <typename State, int (*Configure)(State*, const kf_config*), void (*Reset)(State*),
          dsp_u32 (*Step)(State*, dsp_u32)>
void full_steps(benchmark::State& st) {
  const Data& d = data();
  State s{};
  Configure(&s, &d.config);
  for (auto _ : st) {
    std::uint32_t acc = 0;
    for (std::size_t k = 0; k < 100000; ++k) {
      if ((k & 15u) == 0) Reset(&s);
      acc ^= Step(&s, d.words[k]);
    }
    benchmark::DoNotOptimize(acc);
  }
  st.SetItemsProcessed(static_cast<std::int64_t>(st.iterations()) * 100000);
}
void BM_Double_FullSteps(benchmark::State& st) {
  full_steps<kf_dbl_state, kf_dbl_configure, kf_dbl_reset, kf_dbl_step>(st);
}
void BM_C3x_FullSteps(benchmark::State& st) {
  full_steps<kf_c3x_state, kf_c3x_configure, kf_c3x_reset, kf_c3x_step>(st);
}
BENCHMARK(BM_Double_FullSteps)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_C3x_FullSteps)->Unit(benchmark::kMillisecond);

// Collects each benchmark's samples/s (CPU time) for the summary, and prints as usual.
class SummaryReporter : public benchmark::ConsoleReporter {
 public:
  void ReportRuns(const std::vector<Run>& runs) override {
    for (const Run& r : runs) {
      if (r.run_type != Run::RT_Iteration || r.error_occurred) continue;
      const auto it = r.counters.find("items_per_second");
      if (it == r.counters.end()) continue;
      const std::string& name = r.run_name.function_name;
      if (!rates_.count(name)) order_.push_back(name);
      rates_[name].push_back(it->second.value);
    }
    ConsoleReporter::ReportRuns(runs);
  }
  // median over repetitions
  double rate(const std::string& name) const {
    const auto it = rates_.find(name);
    if (it == rates_.end()) return 0;
    std::vector<double> v = it->second;
    std::sort(v.begin(), v.end());
    return v[v.size() / 2];
  }
  bool has(const std::string& name) const { return rates_.count(name) != 0; }
  const std::vector<std::string>& names() const { return order_; }  // in the order they ran

 private:
  std::map<std::string, std::vector<double>> rates_;
  std::vector<std::string> order_;
};

void print_summary(const SummaryReporter& rep) {
  const std::string yard = "BM_Yardstick_SteadyGainLoop";
  const std::map<std::string, double> targets = {{"BM_DoubleReference_Values", 150e6},
                                                 {"BM_DoubleReference_Words", 150e6},
                                                 {"BM_C3xModelled", 20e6}};
  std::printf("\nSummary (CPU time, samples/s per core; ratio to %s):\n", yard.c_str());
  std::printf("  %-34s %12s %8s %10s\n", "benchmark", "M samples/s", "ratio", "target");
  const double y = rep.rate(yard);
  bool all_met = true;
  for (const std::string& name : rep.names()) {
    const double r = rep.rate(name);
    std::string target = "-";
    const auto t = targets.find(name);
    if (t != targets.end()) {
      const bool met = r >= t->second;
      all_met = all_met && met;
      char buf[64];
      std::snprintf(buf, sizeof buf, ">= %.0f M %s", t->second / 1e6, met ? "met" : "NOT MET");
      target = buf;
    }
    if (y > 0)
      std::printf("  %-34s %12.1f %8.2f %s\n", name.c_str(), r / 1e6, r / y, target.c_str());
    else
      std::printf("  %-34s %12.1f %8s %s\n", name.c_str(), r / 1e6, "-", target.c_str());
  }
  for (const auto& [name, _] : targets)
    if (!rep.has(name)) all_met = false;
  std::printf("%s\n", all_met ? "All targets met." : "Not all targets met (or not all target benchmarks ran).");
}

}  // namespace

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  SummaryReporter reporter;
  benchmark::RunSpecifiedBenchmarks(&reporter);
  print_summary(reporter);
  benchmark::Shutdown();
  return 0;
}
