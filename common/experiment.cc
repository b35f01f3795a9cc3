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
};

RunOutput RunOne(const Environment& prototype, const MethodSpec& method,
                 const ExperimentOptions& options, int run) {
  RunOutput out;
  Environment env = prototype;
  Rng rng = MakeRng(options.seed, 2 * static_cast<uint64_t>(run));
  if (method.kind == MethodSpec::Kind::kPolicyReuse) {
    PolicyReuseConfig config = method.reuse;
    config.learning = options.learning;
    auto result = RunPolicyReuse(env, method.candidates, config, rng);
    if (!result.ok()) {
      out.status = result.status();
      return out;
    }
    for (const TrialOutcome& o : result->trials) out.gains.push_back(o.gain);
    out.chosen = result->chosen;
    return out;
  }
  auto explorer = MakeExplorer(method.strategy, method.past, env.num_states());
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
  Rng test_rng = MakeRng(options.seed, 2 * static_cast<uint64_t>(run) + 1);
  for (const QTable& snapshot : snapshots) {
    const GreedyTest t = TestGreedy(env, snapshot, options.learning, options.test_trials, test_rng);
    out.test_gain.push_back(t.mean_gain);
    out.test_steps.push_back(t.mean_steps);
  }
  return out;
}

}  // namespace

absl::StatusOr<std::vector<MethodResult>> RunExperiment(const Environment& env,
                                                        const std::vector<MethodSpec>& methods,
                                                        const ExperimentOptions& options) {
  if (options.runs < 1) return absl::InvalidArgumentError("runs must be at least 1");
  if (options.trials < 0) return absl::InvalidArgumentError("trials must not be negative");
  if (auto s = ValidateLearningParams(options.learning); !s.ok()) return s;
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
    }
    r.learning = MeanAndStddev(curves);
    r.test_gain = MeanAndStddev(test_gain);
    r.test_steps = MeanAndStddev(test_steps);
    for (size_t t = 0; t < r.test_gain.mean.size(); ++t) {
      r.test_trials.push_back(static_cast<int>(t + 1) * options.test_every);
    }
    if (methods[j].kind != MethodSpec::Kind::kPolicyReuse) r.chosen.clear();
  }
  return results;
}

}  // namespace policy_reuse
