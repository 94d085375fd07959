// Link efficiency: the pipelined session streaming through `vc33-emu --baud 115200` (a UART's
// pace, 8N1: 11520 bytes/s each way). With 4-byte samples the line's sample capacity is
// 11520 / 4 = 2880 samples/s; the requirement is >= 90 % of it (2592 samples/s) end to end.
// Counters: samples_per_s, capacity_ratio (achieved / 2880), framing_ratio (the best any
// protocol with this frame layout can do: payload bytes / line bytes of a FILTERED frame).
// The paced case streams at a fixed real-time rate below the line's capacity (2500 samples/s,
// 87 %): overruns (batches answered later than the window's span after their due time) must be 0,
// worst_lateness_ms says how close it came.
#include <cstdlib>
#include <random>

#include <benchmark/benchmark.h>
#include <fmt/core.h>

#include "drivers/emulator_transport.hpp"
#include "drivers/link_session.hpp"
#include "../../tests/common/paper_config.hpp"

extern "C" {
#include "c3x_float.h"
}

namespace {

constexpr double kBaud = 115200;
constexpr double kLineBytesPerS = kBaud / 10;           // 8N1: 10 bits per byte
constexpr double kSampleCapacity = kLineBytesPerS / 4;  // 2880 samples/s

// The paper's filter, R/Q = 10 (the tests' fixture).
drivers::FilterConfig config() { return drivers::filter_config(test_common::paper_configure(1e-7)); }

void BM_LinkAt115200(benchmark::State& state) {
  const auto batch = static_cast<unsigned>(state.range(0));
  const auto window = static_cast<unsigned>(state.range(1));
  const auto rate = static_cast<double>(state.range(2));
  // ~20 s of line time: long enough that the pipeline fill (one window, ~0.4 s) is amortised
  // as it is in a real run, short enough for a benchmark (10 s when paced).
  const std::size_t n = rate > 0 ? static_cast<std::size_t>(10 * rate) : 57600;
  std::mt19937_64 rng(1);
  std::normal_distribution<double> noise(0.0, 8e-4);
  std::vector<std::uint32_t> in(n), out(n);
  for (auto& w : in) w = c3x_from_double(2.4899 + noise(rng));

  drivers::EmulatorTransport emu(drivers::EmulatorOptions{VC33_EMU_PATH, {"--baud", "115200", "--log-level", "error"}, false, 5000, 1000});
  if (auto rc = emu.open(); !rc) {
    state.SkipWithError(rc.error().message.c_str());
    return;
  }
  drivers::SessionOptions o;
  o.batch_samples = batch;
  o.window_frames = window;
  o.frame_timeout_ms = 3000;
  o.link_timeout_ms = 5000;
  o.pacing_samples_per_s = rate;
  drivers::LinkSession session(emu, o);
  if (auto h = session.handshake(); !h) {
    state.SkipWithError(h.error().message.c_str());
    return;
  }
  if (auto rc = session.configure(config()); !rc) {
    state.SkipWithError(rc.error().message.c_str());
    return;
  }
  drivers::LinkStats stats;
  for (auto _ : state) {
    state.PauseTiming();
    if (auto rc = session.reset(); !rc) {
      state.SkipWithError(rc.error().message.c_str());
      return;
    }
    state.ResumeTiming();
    auto r = session.stream(in, out);
    if (!r) {
      state.SkipWithError(r.error().message.c_str());
      return;
    }
    stats = *r;
  }
  // A FILTERED frame of `batch` samples on the line: header 6 + payload 10 + 4*batch + CRC 4,
  // COBS (+1 per 254, +1), delimiter 1.
  const double frame = 6 + 10 + 4.0 * batch + 4;
  const double line_bytes = frame + std::ceil(frame / 254.0) + 1;
  state.counters["samples_per_s"] = stats.samples_per_s;
  state.counters["capacity_ratio"] = stats.samples_per_s / kSampleCapacity;
  state.counters["framing_ratio"] = 4.0 * batch / line_bytes;
  state.counters["rtt_median_ms"] = stats.rtt_median_ms;
  state.counters["rtt_p99_ms"] = stats.rtt_p99_ms;
  state.counters["retransmits"] = static_cast<double>(stats.retransmits);
  state.counters["timeouts"] = static_cast<double>(stats.timeouts);
  state.counters["overruns"] = static_cast<double>(stats.overruns);
  state.counters["worst_lateness_ms"] = stats.worst_lateness_ms;
  state.SetItemsProcessed(static_cast<std::int64_t>(n));
}

}  // namespace

// {batch samples per frame, window frames, pacing samples/s (0 = unpaced)}: the production
// setting first, then smaller frames, then a paced run.
BENCHMARK(BM_LinkAt115200)
    ->Args({128, 8, 0})
    ->Args({64, 8, 0})
    ->Args({32, 8, 0})
    ->Args({128, 8, 2500})
    ->Iterations(1)
    ->UseRealTime()
    ->Unit(benchmark::kSecond);

BENCHMARK_MAIN();
