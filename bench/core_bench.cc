// Throughput of the learning core, single-threaded: selection over a library
// of N policies (the prior, and the prior plus the bandit's trials); environment steps per
// second (items_per_second) of Q-learning under each exploration strategy
// of the paper, of the greedy tests, and of Environment::Step alone; and the
// Q table codec on a 1000x1000 domain's table (bytes_per_second), which a
// big domain's job runs on every candidate and on its result.
//
// The learning benchmarks replay the experiments' pattern: one trial per
// iteration, a fresh Q table every K = 2000 trials so that the schedules
// (epsilon, tau) sweep their whole range as in a learning process.
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "benchmark/benchmark.h"
#include "common/converged_policy.h"
#include "common/environment.h"
#include "common/evaluation.h"
#include "common/exploration.h"
#include "common/library_prior.h"
#include "common/office.h"
#include "common/policy_codec.h"
#include "common/q_learning.h"
#include "common/q_table.h"
#include "common/random.h"
#include "common/reuse_method.h"

namespace policy_reuse {
namespace {

constexpr int kTrialsPerProcess = 2000;  // K of the paper.

Environment OmegaEnvironment() { return *Environment::Create(OfficeMap(), OfficeTaskOmega()); }

// Pi_4, the most useful past policy for Omega, learned once per process.
const QTable& ConvergedPi4() {
  static const QTable* const q = [] {
    const Environment env = *Environment::Create(OfficeMap(), OfficePastTask(4));
    return new QTable(LearnConvergedPolicy(env, /*seed=*/4));
  }();
  return *q;
}

void BM_LearnSteps(benchmark::State& state, StrategyKind kind) {
  Environment env = OmegaEnvironment();
  const QTable* past = kind == StrategyKind::kPiReuse ? &ConvergedPi4() : nullptr;
  std::unique_ptr<Explorer> explorer = *MakeExplorer(PaperStrategy(kind), past, env.num_states());
  const LearningParams params;  // The paper's alpha, gamma and H.
  Rng rng = MakeRng(1, 0);
  QTable q(env.num_states());
  int trial = 0;
  int64_t steps = 0;
  for (auto _ : state) {
    if (trial == kTrialsPerProcess) {
      q = QTable(env.num_states());
      trial = 0;
    }
    explorer->BeginTrial(trial++);
    const TrialOutcome outcome = RunLearningTrial(env, q, *explorer, params, rng);
    steps += outcome.steps;
    benchmark::DoNotOptimize(outcome.gain);
  }
  state.SetItemsProcessed(steps);
  state.counters["steps_per_trial"] =
      benchmark::Counter(static_cast<double>(steps) / static_cast<double>(state.iterations()));
}
BENCHMARK_CAPTURE(BM_LearnSteps, random, StrategyKind::kRandom);
BENCHMARK_CAPTURE(BM_LearnSteps, greedy, StrategyKind::kGreedy);
BENCHMARK_CAPTURE(BM_LearnSteps, epsilon_greedy, StrategyKind::kEpsilonGreedy);
BENCHMARK_CAPTURE(BM_LearnSteps, boltzmann, StrategyKind::kBoltzmann);
BENCHMARK_CAPTURE(BM_LearnSteps, pi_reuse_pi4, StrategyKind::kPiReuse);

// The paper's test of a Q snapshot: greedy trials with no update, here of
// the converged Pi_4 on its own task (short trials, about 10 steps).
void BM_GreedyTestSteps(benchmark::State& state) {
  Environment env = *Environment::Create(OfficeMap(), OfficePastTask(4));
  const QTable& q = ConvergedPi4();
  const LearningParams params;
  Rng rng = MakeRng(1, 1);
  constexpr int kTrials = 100;
  double steps = 0;
  for (auto _ : state) {
    const GreedyTest t = TestGreedy(env, q, params, kTrials, rng);
    steps += t.mean_steps * kTrials;
  }
  state.SetItemsProcessed(static_cast<int64_t>(steps));
}
BENCHMARK(BM_GreedyTestSteps);

// Environment::Step alone with uniformly random actions, drawn up front so
// that their cost is not counted; a goal restarts the trial.
void BM_EnvironmentStep(benchmark::State& state) {
  Environment env = OmegaEnvironment();
  Rng rng = MakeRng(1, 2);
  std::vector<Action> actions(4096);
  for (Action& a : actions) a = static_cast<Action>(UniformIndex(rng, kNumActions));
  env.Reset(rng);
  size_t i = 0;
  for (auto _ : state) {
    const StepResult r = env.Step(actions[i++ & 4095], rng);
    if (r.terminal) env.Reset(rng);
    benchmark::DoNotOptimize(r.state);
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_EnvironmentStep);

// A 1000x1000 domain's table, 32 MB in the binary form.
const QTable& BigTable() {
  static const QTable* const q = [] {
    auto* t = new QTable(1000 * 1000);
    for (size_t i = 0; i < t->values().size(); ++i) t->mutable_values()[i] = 1e-7 * i;
    return t;
  }();
  return *q;
}

void BM_EncodeQTableBinary1000x1000(benchmark::State& state) {
  for (auto _ : state) benchmark::DoNotOptimize(EncodeQTableBinary(BigTable()));
  state.SetBytesProcessed(state.iterations() * BigTable().values().size() * 8);
}
BENCHMARK(BM_EncodeQTableBinary1000x1000)->Unit(benchmark::kMillisecond);

void BM_DecodeQTableBinary1000x1000(benchmark::State& state) {
  const std::string bytes = EncodeQTableBinary(BigTable());
  for (auto _ : state) benchmark::DoNotOptimize(DecodeQTableBinary(bytes));
  state.SetBytesProcessed(state.iterations() * bytes.size());
}
BENCHMARK(BM_DecodeQTableBinary1000x1000)->Unit(benchmark::kMillisecond);

void BM_QTableChecksum1000x1000(benchmark::State& state) {
  const std::string bytes = EncodeQTableBinary(BigTable());
  for (auto _ : state) benchmark::DoNotOptimize(QTableChecksum(bytes));
  state.SetBytesProcessed(state.iterations() * bytes.size());
}
BENCHMARK(BM_QTableChecksum1000x1000)->Unit(benchmark::kMillisecond);

// Step with the noise given: the geometry (move, obstacle test, state of the
// new position) without the two random draws.
void BM_EnvironmentStepWithNoise(benchmark::State& state) {
  Environment env = OmegaEnvironment();
  Rng rng = MakeRng(1, 3);
  std::vector<Action> actions(4096);
  std::vector<double> noise(8192);
  for (Action& a : actions) a = static_cast<Action>(UniformIndex(rng, kNumActions));
  for (double& n : noise) n = UniformIn(rng, -0.2, 0.2);
  env.Reset(rng);
  size_t i = 0;
  for (auto _ : state) {
    const size_t k = i++ & 4095;
    const StepResult r = env.StepWithNoise(actions[k], noise[2 * k], noise[2 * k + 1]);
    if (r.terminal) env.Reset(rng);
    benchmark::DoNotOptimize(r.state);
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_EnvironmentStepWithNoise);

// The random number engine by itself, for scale: a step draws two to four
// numbers.
void BM_RngDraw(benchmark::State& state) {
  Rng rng = MakeRng(1, 4);
  for (auto _ : state) benchmark::DoNotOptimize(rng());
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_RngDraw);

// Selection over a library of N policies (4, 64, 1,024, 10,000) of the
// office domain with goals on random free cells. BM_PriorRank is the prior
// alone (library_prior.h: a breadth-first search, then a partial sort),
// BM_SelectOnLibrary the whole default selection: the prior, then the
// bandit's K_s = 100 selection trials on the top 4 (K_r = 0). The Q tables
// are one converged Pi_4 shared by every entry: the cost of a trial does
// not depend on which table it reuses.
std::vector<LibraryEntry> RandomLibrary(int n) {
  const GridMap& map = OfficeMap();
  Rng rng = MakeRng(5, static_cast<uint64_t>(n));
  std::vector<LibraryEntry> library(n);
  for (int k = 0; k < n; ++k) {
    library[k].num_states = map.num_cells();
    library[k].goals = {map.CellAt(map.free_cells()[UniformIndex(rng, map.free_cells().size())])};
  }
  return library;
}

void BM_PriorRank(benchmark::State& state) {
  const std::vector<LibraryEntry> library = RandomLibrary(static_cast<int>(state.range(0)));
  for (auto _ : state) {
    auto ranking = RankLibrary(OfficeMap(), OfficeTaskOmega(), library, PriorConfig{}, 4);
    benchmark::DoNotOptimize(ranking);
  }
  state.SetItemsProcessed(state.iterations() * state.range(0));
}
BENCHMARK(BM_PriorRank)->Arg(4)->Arg(64)->Arg(1024)->Arg(10000)->Unit(benchmark::kMicrosecond);

void BM_SelectOnLibrary(benchmark::State& state) {
  const std::vector<LibraryEntry> library = RandomLibrary(static_cast<int>(state.range(0)));
  Environment env = OmegaEnvironment();
  MethodConfig config;
  config.kind = MethodKind::kBandit;
  config.reuse_trials = 0;
  const PolicyLoader load = [](int) -> absl::StatusOr<const QTable*> { return &ConvergedPi4(); };
  Rng rng = MakeRng(1, 5);
  for (auto _ : state) {
    auto run = RunOnLibrary(env, OfficeTaskOmega(), library, load, config, PriorConfig{}, rng);
    benchmark::DoNotOptimize(run);
  }
  state.counters["trials"] = config.selection_trials;
}
BENCHMARK(BM_SelectOnLibrary)
    ->Arg(4)
    ->Arg(64)
    ->Arg(1024)
    ->Arg(10000)
    ->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace policy_reuse

BENCHMARK_MAIN();
