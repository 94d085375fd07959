// The phases of a paper run (scenarios/paper.toml: 1e5 samples) that need no board, and the
// database sink, each timed alone. The board's output is the bit-exact C3x model's (what the
// emulator sends). Figures: docs/performance.md, "End to end".
#include <unistd.h>

#include <filesystem>

#include <benchmark/benchmark.h>

#include "rig/core/phases.hpp"
#include "rig/core/run_sinks.hpp"
#include "rig/core/runner.hpp"

namespace {

using namespace rig::core;

const Scenario& paper() {
  static const Scenario s = load_scenario(std::filesystem::path(RIG_SOURCE_DIR) / "scenarios/paper.toml");
  return s;
}

struct Prepared {
  SourceRecord source = source_phase(paper());
  Calibration calibration = calibrate_phase(paper(), source);
  Plan plan = plan_phase(paper(), source, calibration);
  Capture capture;
  drivers::BoardInfo board;
  Prepared() {
    dsp::filter::ModelledFilter model(plan.design.config);
    capture.output_words = model.run(plan.input_words);
    capture.stats.batch_samples = 128;
    capture.stats.board_cycles_per_batch_mean = 6000;
    capture.end_fault_flags = 0;
    board.float_format = drivers::FloatFormat::c3x;
    board.cpu_hz = 150'000'000;
  }
};
const Prepared& prepared() {
  static const Prepared p;
  return p;
}

void BM_Source(benchmark::State& st) {
  for (auto _ : st) benchmark::DoNotOptimize(source_phase(paper()));
}
void BM_Calibrate(benchmark::State& st) {
  const auto& p = prepared();
  for (auto _ : st) benchmark::DoNotOptimize(calibrate_phase(paper(), p.source));
}
void BM_Plan(benchmark::State& st) {
  const auto& p = prepared();
  for (auto _ : st) benchmark::DoNotOptimize(plan_phase(paper(), p.source, p.calibration));
}
void BM_Score(benchmark::State& st) {
  const auto& p = prepared();
  for (auto _ : st)
    benchmark::DoNotOptimize(score_phase(ScoreInput{paper(), p.source, p.calibration, p.plan, p.capture, p.board}));
}
// The record phase's database part: begin + finish of one run with its metrics, criteria and the
// three 1e5-sample streams, into a fresh SQLite file (WAL).
void BM_RecordDatabase(benchmark::State& st) {
  const auto& p = prepared();
  const Scores scores = score_phase(ScoreInput{paper(), p.source, p.calibration, p.plan, p.capture, p.board});
  RunArtifacts art;
  art.streams = {rig::db::Stream::from_c3x_words(rig::db::StreamKind::kRaw, 100.0, p.plan.input_words),
                 rig::db::Stream::from_c3x_words(rig::db::StreamKind::kBoard, 100.0, p.capture.output_words),
                 rig::db::Stream::from_doubles(rig::db::StreamKind::kReference, 100.0, scores.reference)};
  const auto dir = std::filesystem::temp_directory_path() / ("rig-bench-record-" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  DatabaseSink sink((dir / "r.sqlite").string(), "bench", "bench");
  for (auto _ : st) {
    RunOutcome out;
    out.status = scores.failures.empty() ? RunOutcome::Status::Passed : RunOutcome::Status::Failed;
    out.metrics = scores.metrics;
    out.criteria = scores.criteria;
    out.samples = p.plan.input_words.size();
    sink.begin(paper(), RunStart{"bench", p.board});
    sink.finish(paper(), out, art);
  }
  std::filesystem::remove_all(dir);
}

BENCHMARK(BM_Source)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Calibrate)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Plan)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Score)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_RecordDatabase)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
