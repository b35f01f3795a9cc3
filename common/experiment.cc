#include "common/experiment.h"

#include <memory>
#include <utility>

#include "absl/strings/str_cat.h"
#include "common/parallel.h"
#include "common/random.h"

namespace policy_reuse {
namespace {

struct RunOutput {
  absl::Status status;
  std::vector<double> gains;
  std::vector<double> test_gain;
  std::vector<double> test_steps;
  int chosen = -1;
  std::vector<double> candidate_w;
};

// Collects a kMethod run's gains and test snapshots.
class Collector final : public MethodObserver {
 public:
  Collector(RunOutput& out, int test_every, std::vector<QTable>& snapshots)
      : out_(out), test_every_(test_every), snapshots_(snapshots) {}
  bool OnTrial(const MethodTrial& t) override {
    out_.gains.push_back(t.outcome.gain);
    if (test_every_ > 0 && (t.trial + 1) % test_every_ == 0) snapshots_.push_back(*t.learning);
    return true;
  }

 private:
  RunOutput& out_;
  int test_every_;
  std::vector<QTable>& snapshots_;
};

void TestSnapshots(Environment& env, const std::vector<QTable>& snapshots,
                   const ExperimentOptions& options, int run, RunOutput& out) {
  Rng test_rng = MakeRng(options.seed, 2 * static_cast<uint64_t>(run) + 1);
  for (const QTable& snapshot : snapshots) {
    const GreedyTest t = TestGreedy(env, snapshot, options.learning, options.test_trials, test_rng);
    out.test_gain.push_back(t.mean_gain);
    out.test_steps.push_back(t.mean_steps);
  }
}

RunOutput RunOne(const Environment& prototype, const MethodSpec& method,
                 const ExperimentOptions& options, int run) {
  RunOutput out;
  Environment env = prototype;
  Rng rng = MakeRng(options.seed, 2 * static_cast<uint64_t>(run));
  const std::vector<const QTable*>& candidates =
      method.candidates_per_run.empty() ? method.candidates : method.candidates_per_run[run];
  if (method.kind == MethodSpec::Kind::kMethod) {
    MethodConfig config = method.method;
    config.learning = options.learning;
    auto made = MakeMethod(config);
    if (!made.ok()) {
      out.status = made.status();
      return out;
    }
    std::vector<QTable> snapshots;
    Collector collector(out, options.test_every, snapshots);
    out.gains.reserve(config.total_trials());
    auto result = (*made)->Run(env, candidates, rng, &collector);
    if (!result.ok()) {
      out.status = result.status();
      return out;
    }
    out.chosen = result->chosen;
    for (const PolicyReport& c : result->candidates) out.candidate_w.push_back(c.w);
    TestSnapshots(env, snapshots, options, run, out);
    return out;
  }
  if (method.kind == MethodSpec::Kind::kPolicyReuse) {
    PolicyReuseConfig config = method.reuse;
    config.learning = options.learning;
    auto result = RunPolicyReuse(env, candidates, config, rng);
    if (!result.ok()) {
      out.status = result.status();
      return out;
    }
    for (const TrialOutcome& o : result->trials) out.gains.push_back(o.gain);
    out.chosen = result->chosen;
    return out;
  }
  const QTable* past = method.past_per_run.empty() ? method.past : method.past_per_run[run];
  auto explorer = MakeExplorer(method.strategy, past, env.num_states());
  if (!explorer.ok()) {
    out.status = explorer.status();
    return out;
  }
  QTable q(env.num_states());
  std::vector<QTable> snapshots;
  out.gains.reserve(options.trials);
  Learn(env, q, **explorer, options.learning, options.trials, rng,
        [&](int k, const TrialOutcome& o) {
          out.gains.push_back(o.gain);
          if (options.test_every > 0 && (k + 1) % options.test_every == 0) snapshots.push_back(q);
          return true;
        });
  TestSnapshots(env, snapshots, options, run, out);
  return out;
}

}  // namespace

absl::StatusOr<std::vector<MethodResult>> RunExperiment(const Environment& env,
                                                        const std::vector<MethodSpec>& methods,
                                                        const ExperimentOptions& options) {
  if (options.runs < 1) return absl::InvalidArgumentError("runs must be at least 1");
  if (options.trials < 0) return absl::InvalidArgumentError("trials must not be negative");
  if (auto s = ValidateLearningParams(options.learning); !s.ok()) return s;
  for (const MethodSpec& method : methods) {
    const size_t runs = static_cast<size_t>(options.runs);
    if ((!method.past_per_run.empty() && method.past_per_run.size() != runs) ||
        (!method.candidates_per_run.empty() && method.candidates_per_run.size() != runs)) {
      return absl::InvalidArgumentError(
          absl::StrCat("method '", method.name, "': a per-run library needs ", runs, " entries"));
    }
  }
  const int m = static_cast<int>(methods.size());
  std::vector<RunOutput> outputs(static_cast<size_t>(m) * options.runs);
  ParallelFor(static_cast<int>(outputs.size()), options.threads, [&](int i) {
    outputs[i] = RunOne(env, methods[i / options.runs], options, i % options.runs);
  });

  std::vector<MethodResult> results(m);
  for (int j = 0; j < m; ++j) {
    MethodResult& r = results[j];
    r.name = methods[j].name;
    std::vector<std::vector<double>> curves, test_gain, test_steps;
    for (int run = 0; run < options.runs; ++run) {
      RunOutput& o = outputs[static_cast<size_t>(j) * options.runs + run];
      if (!o.status.ok()) {
        return absl::Status(o.status.code(),
                            absl::StrCat("method '", r.name, "': ", o.status.message()));
      }
      curves.push_back(RunningAverage(o.gains));
      test_gain.push_back(std::move(o.test_gain));
      test_steps.push_back(std::move(o.test_steps));
      r.gains.push_back(std::move(o.gains));
      r.chosen.push_back(o.chosen);
      r.candidate_w.push_back(std::move(o.candidate_w));
    }
    r.learning = MeanAndStddev(curves);
    r.test_gain = MeanAndStddev(test_gain);
    r.test_steps = MeanAndStddev(test_steps);
    for (size_t t = 0; t < r.test_gain.mean.size(); ++t) {
      r.test_trials.push_back(static_cast<int>(t + 1) * options.test_every);
    }
    if (methods[j].kind == MethodSpec::Kind::kStrategy) r.chosen.clear();
    if (methods[j].kind != MethodSpec::Kind::kMethod) r.candidate_w.clear();
  }
  return results;
}

}  // namespace policy_reuse
