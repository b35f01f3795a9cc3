#include "common/table2_method.h"

#include <utility>

#include "common/method_recorder.h"

namespace policy_reuse {
namespace {

// Turns RunPolicyReuse's reports into the recorder's.
class Adapter final : public PolicyReuseObserver {
 public:
  explicit Adapter(MethodRecorder& recorder)
      : recorder_(recorder), selection_(recorder.num_candidates()) {}

  bool OnTrial(ReusePhase, int, int, int, const TrialOutcome&) override { return true; }
  bool OnTrialWithTable(ReusePhase phase, int candidate, int /*trial*/, int /*phase_trial*/,
                        const TrialOutcome& outcome, const QTable& learning) override {
    switch (phase) {
      case ReusePhase::kSelection:
        selection_[candidate].Add(outcome.gain);
        recorder_.SetOneHot(candidate);
        return recorder_.Record(MethodPhase::kSelection, candidate, outcome, learning);
      case ReusePhase::kReuse:
        recorder_.SetOneHot(candidate);
        return recorder_.Record(MethodPhase::kReuse, candidate, outcome, learning,
                                /*count=*/false);
      case ReusePhase::kScratch:
        recorder_.SetOneHot(kNewPolicy);
        return recorder_.Record(MethodPhase::kScratch, kNewPolicy, outcome, learning);
    }
    return true;
  }
  void OnCandidateScored(int candidate, double /*similarity*/) override {
    recorder_.CandidateClosed(candidate);
  }
  void OnSelected(int chosen) override { recorder_.Selected(chosen); }

  const std::vector<GainStats>& selection() const { return selection_; }

 private:
  MethodRecorder& recorder_;
  std::vector<GainStats> selection_;
};

}  // namespace

absl::StatusOr<MethodRunResult> Table2Method::Run(Environment& env,
                                                  const std::vector<const QTable*>& candidates,
                                                  Rng& rng, MethodObserver* observer) const {
  if (auto s = CheckCandidates(env, candidates); !s.ok()) return s;
  MethodRecorder recorder(kind(), static_cast<int>(candidates.size()), config().total_trials(),
                          observer);
  Adapter adapter(recorder);
  auto run = RunPolicyReuse(env, candidates, Table2Config(config()), rng, &adapter);
  if (!run.ok()) return run.status();
  return recorder.Finish(adapter.selection(), {}, run->chosen, std::move(run->learned));
}

}  // namespace policy_reuse
