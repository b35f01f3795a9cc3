// Wall time of the whole experiment of prexperiment, without writing files,
// on two threads: learning the past policies, then Figures 1 and 3-6 with
// the paper's defaults (10 runs, K = 2000, a 1000-trial test every 100).
// The CPU column is the whole process's, summed over its threads.
#include <vector>

#include "benchmark/benchmark.h"
#include "common/q_table.h"
#include "experiment/paper_figures.h"

namespace policy_reuse {
namespace {

constexpr int kThreads = 2;

PaperOptions Defaults() {
  PaperOptions options;
  options.threads = kThreads;
  return options;
}

void BM_LearnPastPolicies(benchmark::State& state) {
  for (auto _ : state) {
    auto past = LearnPastPolicies(/*seed=*/1, kThreads);
    benchmark::DoNotOptimize(past->front().values().data());
  }
}
BENCHMARK(BM_LearnPastPolicies)
    ->Unit(benchmark::kMillisecond)
    ->MeasureProcessCPUTime()
    ->UseRealTime();

void RunFigures(const PaperOptions& options, std::vector<QTable> past) {
  PaperFigures figures(options, std::move(past));
  for (const int f : options.figures) {
    auto figure = figures.Run(f);
    benchmark::DoNotOptimize(figure->panels.size());
  }
}

// Figures 1 and 3-6 given the past policies.
void BM_PaperFigures(benchmark::State& state) {
  const PaperOptions options = Defaults();
  const std::vector<QTable> past = *LearnPastPolicies(options.seed, kThreads);
  for (auto _ : state) RunFigures(options, past);
}
BENCHMARK(BM_PaperFigures)->Unit(benchmark::kMillisecond)->MeasureProcessCPUTime()->UseRealTime();

// Everything prexperiment computes with its defaults.
void BM_FullExperiment(benchmark::State& state) {
  const PaperOptions options = Defaults();
  for (auto _ : state) RunFigures(options, *LearnPastPolicies(options.seed, kThreads));
}
BENCHMARK(BM_FullExperiment)->Unit(benchmark::kMillisecond)->MeasureProcessCPUTime()->UseRealTime();

}  // namespace
}  // namespace policy_reuse

BENCHMARK_MAIN();
