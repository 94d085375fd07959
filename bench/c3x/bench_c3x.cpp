// Google Benchmark programs for the C3x float model: per-instruction cost (the model and its
// host-only fast exact versions) and a scalar Kalman-like update of the size the board filter
// runs per sample.
#include <benchmark/benchmark.h>

#include <cstdint>
#include <vector>

#include "c3x_fast.hpp"
#include "c3x_float.h"

namespace {

std::vector<c3x_ext> operands(std::size_t n) {
  std::vector<c3x_ext> v(n);
  std::uint32_t s = 12345u;
  for (auto& x : v) {
    s = s * 1664525u + 1013904223u;
    x.exp = static_cast<dsp_i32>((s >> 24) % 40) - 20;
    s = s * 1664525u + 1013904223u;
    x.mant = s;
  }
  return v;
}

template <c3x_ext (*Op)(c3x_ext, c3x_ext, unsigned*)>
void BM_binary(benchmark::State& state) {
  const auto v = operands(1024);
  unsigned flags = 0;
  std::size_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(Op(v[i & 1023], v[(i + 1) & 1023], &flags));
    ++i;
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations()));
}
BENCHMARK(BM_binary<c3x_addf>)->Name("addf");
BENCHMARK(BM_binary<c3x_subf>)->Name("subf");
BENCHMARK(BM_binary<c3x_mpyf>)->Name("mpyf");
BENCHMARK(BM_binary<c3x_divf>)->Name("divf");

// The host-only exact fast versions (c3x_fast.hpp), same operands. Throughput of independent
// operations (the filter's chain is latency-bound; bench_filter measures that).
template <dsp::c3x::Reg (*Op)(dsp::c3x::Reg, dsp::c3x::Reg, unsigned&)>
void BM_fast_binary(benchmark::State& state) {
  std::vector<dsp::c3x::Reg> v;
  for (const c3x_ext& x : operands(1024)) v.push_back(dsp::c3x::to_reg(x));
  unsigned flags = 0;
  std::size_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(Op(v[i & 1023], v[(i + 1) & 1023], flags));
    ++i;
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations()));
}
BENCHMARK(BM_fast_binary<dsp::c3x::addf>)->Name("fast_addf");
BENCHMARK(BM_fast_binary<dsp::c3x::subf>)->Name("fast_subf");
BENCHMARK(BM_fast_binary<dsp::c3x::mpyf>)->Name("fast_mpyf");

void BM_rnd(benchmark::State& state) {
  const auto v = operands(1024);
  std::size_t i = 0;
  for (auto _ : state) benchmark::DoNotOptimize(c3x_rnd(v[i++ & 1023], nullptr));
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations()));
}
BENCHMARK(BM_rnd)->Name("rnd");

void BM_rcp(benchmark::State& state) {
  const auto v = operands(1024);
  std::size_t i = 0;
  for (auto _ : state) benchmark::DoNotOptimize(c3x_rcp(v[i++ & 1023], nullptr));
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations()));
}
BENCHMARK(BM_rcp)->Name("rcp");

void BM_ieee_round_trip(benchmark::State& state) {
  std::uint32_t w = 0x3F800000u;
  for (auto _ : state) {
    w = c3x_to_ieee32(c3x_from_ieee32(w)) + 1u;
    benchmark::DoNotOptimize(w);
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations()));
}
BENCHMARK(BM_ieee_round_trip)->Name("ieee_round_trip");

// One scalar AR(2) Kalman step in the model's arithmetic (predict 2x2, gain with one divide,
// update, covariance): about 30 operations, as the board's kf_step.
void BM_kalman_like_step(benchmark::State& state) {
  const auto z = operands(4096);
  const c3x_ext a11 = c3x_ext_from_double(1.023), a12 = c3x_ext_from_double(-0.042);
  const c3x_ext q = c3x_ext_from_double(1e-3), r = c3x_ext_from_double(1e-2);
  c3x_ext x1 = c3x_ext_zero(), x2 = c3x_ext_zero();
  c3x_ext p11 = c3x_ext_from_double(1.0), p12 = c3x_ext_zero(), p22 = c3x_ext_from_double(1.0);
  unsigned f = 0;
  std::size_t i = 0;
  for (auto _ : state) {
    // predict: x = A x, P = A P A' + Q
    const c3x_ext xp = c3x_addf(c3x_mpyf(a11, x1, &f), c3x_mpyf(a12, x2, &f), &f);
    const c3x_ext ap11 = c3x_addf(c3x_mpyf(a11, p11, &f), c3x_mpyf(a12, p12, &f), &f);
    const c3x_ext ap12 = c3x_addf(c3x_mpyf(a11, p12, &f), c3x_mpyf(a12, p22, &f), &f);
    const c3x_ext pp11 = c3x_addf(c3x_addf(c3x_mpyf(ap11, a11, &f), c3x_mpyf(ap12, a12, &f), &f), q, &f);
    const c3x_ext pp12 = ap11, pp22 = p11;
    // gain k = P(:,1) / (P11 + R)
    const c3x_ext inv = c3x_rcp(c3x_addf(pp11, r, &f), &f);
    const c3x_ext k1 = c3x_mpyf(pp11, inv, &f), k2 = c3x_mpyf(pp12, inv, &f);
    // update
    const c3x_ext innov = c3x_subf(c3x_ext_from_single(c3x_ext_to_single(z[i++ & 4095])), xp, &f);
    x2 = c3x_addf(x1, c3x_mpyf(k2, innov, &f), &f);
    x1 = c3x_rnd(c3x_addf(xp, c3x_mpyf(k1, innov, &f), &f), &f);
    p11 = c3x_subf(pp11, c3x_mpyf(k1, pp11, &f), &f);
    p12 = c3x_subf(pp12, c3x_mpyf(k1, pp12, &f), &f);
    p22 = c3x_subf(pp22, c3x_mpyf(k2, pp12, &f), &f);
    benchmark::DoNotOptimize(x1);
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations()));
}
BENCHMARK(BM_kalman_like_step)->Name("kalman_like_step");

}  // namespace

BENCHMARK_MAIN();
