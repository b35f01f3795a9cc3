#include "server/job_runner.h"

#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/time/clock.h"
#include "common/environment.h"
#include "common/evaluation.h"
#include "common/policy_codec.h"
#include "common/policy_reuse.h"
#include "server/events.h"
#include "server/log.h"
#include "server/names.h"
#include "server/validation.h"

namespace policy_reuse::server {
namespace {

// Numbers a job's events, stores them in batches and publishes each batch
// once committed. Events whose sequence is already in the store (a resumed
// job regenerating its past) are dropped.
class EventSink {
 public:
  EventSink(Store& store, JobStream& stream, pb::Job& job, int64_t stored)
      : store_(store), stream_(stream), job_(job), stored_(stored) {}

  void Emit(pb::JobEvent event) {
    const int64_t sequence = next_++;
    if (sequence <= stored_) return;
    event.set_job(job_.name());
    event.set_sequence(sequence);
    *event.mutable_time() = Now();
    pending_.push_back(std::move(event));
  }

  // Stores pending events when enough have gathered or enough time passed.
  absl::Status MaybeFlush() {
    if (pending_.size() < 256 && absl::Now() - last_flush_ < absl::Milliseconds(50)) {
      return absl::OkStatus();
    }
    return Flush();
  }

  // Stores the job row, the pending events and `policy`, if any, in one
  // transaction, then publishes the events.
  absl::Status Flush(const pb::Policy* policy = nullptr, const std::string* q_binary = nullptr) {
    job_.set_last_sequence(std::max(stored_, next_ - 1));
    absl::Status s = store_.UpdateJob(job_, pending_, policy, q_binary);
    if (!s.ok()) return s;
    stream_.Publish(pending_);
    stored_ = std::max(stored_, next_ - 1);
    pending_.clear();
    last_flush_ = absl::Now();
    return absl::OkStatus();
  }

  // Forgets events that failed to commit.
  void DropPending() {
    next_ -= static_cast<int64_t>(pending_.size());
    pending_.clear();
  }

 private:
  Store& store_;
  JobStream& stream_;
  pb::Job& job_;
  int64_t stored_;
  int64_t next_ = 2;  // Sequence 1 is the QUEUED event written at submission.
  std::vector<pb::JobEvent> pending_;
  absl::Time last_flush_ = absl::Now();
};

pb::Phase ToProto(ReusePhase phase) {
  switch (phase) {
    case ReusePhase::kSelection:
      return pb::SELECTION;
    case ReusePhase::kReuse:
      return pb::REUSE;
    case ReusePhase::kScratch:
      return pb::SCRATCH;
  }
  return pb::PHASE_UNSPECIFIED;
}

class JobObserver final : public PolicyReuseObserver {
 public:
  JobObserver(EventSink& sink, pb::Job& job, const JobControl& control)
      : sink_(sink), job_(job), control_(control) {}

  bool OnTrial(ReusePhase phase, int candidate, int trial, int phase_trial,
               const TrialOutcome& outcome) override {
    gain_sum_ += outcome.gain;
    pb::JobEvent e;
    pb::TrialEvent* t = e.mutable_trial();
    t->set_phase(ToProto(phase));
    if (candidate >= 0) t->set_candidate_policy(job_.spec().candidate_policies(candidate));
    t->set_trial(trial + 1);
    t->set_phase_trial(phase_trial + 1);
    t->set_gain(outcome.gain);
    t->set_average_gain(gain_sum_ / (trial + 1));
    t->set_steps(outcome.steps);
    t->set_reached_goal(outcome.reached_goal);
    t->set_total_trials(job_.spec().total_trials().value());
    pb::JobProgress* p = job_.mutable_progress();
    p->set_trials_done(trial + 1);
    p->set_phase(t->phase());
    p->set_average_gain(t->average_gain());
    sink_.Emit(std::move(e));
    if (absl::Status s = sink_.MaybeFlush(); !s.ok()) {
      error_ = s;
      return false;
    }
    return !control_.cancel.load() && !control_.stop->load();
  }

  void OnCandidateScored(int candidate, double similarity) override {
    pb::JobEvent e;
    FillScore(candidate, similarity, e.mutable_candidate_scored());
    *job_.mutable_result()->add_scores() = e.candidate_scored();
    sink_.Emit(std::move(e));
  }

  void OnSelected(int chosen) override {
    pb::JobEvent e;
    const auto& scores = job_.result().scores();
    *e.mutable_selected() = scores.Get(chosen);
    job_.mutable_result()->set_chosen_policy(scores.Get(chosen).policy());
    sink_.Emit(std::move(e));
  }

  void set_trials_per_candidate(int n) { trials_per_candidate_ = n; }
  double average_gain(int trials) const { return trials > 0 ? gain_sum_ / trials : 0; }
  const absl::Status& error() const { return error_; }

 private:
  void FillScore(int candidate, double similarity, pb::CandidateScore* score) const {
    score->set_policy(job_.spec().candidate_policies(candidate));
    score->set_similarity(similarity);
    score->set_trials(trials_per_candidate_);
  }

  EventSink& sink_;
  pb::Job& job_;
  const JobControl& control_;
  double gain_sum_ = 0;
  int trials_per_candidate_ = 0;
  absl::Status error_;
};

// Everything a job needs from the store, loaded up front.
struct JobInputs {
  std::unique_ptr<Environment> env;
  std::vector<QTable> candidates;
};

absl::StatusOr<JobInputs> LoadInputs(Store& store, const pb::JobSpec& spec) {
  auto domain_id = ParseDomainName("spec.domain", spec.domain());
  if (!domain_id.ok()) return domain_id.status();
  auto domain = store.GetDomain(*domain_id);
  if (!domain.ok()) return domain.status();
  auto map = GridMap::Parse(domain->map_text());
  if (!map.ok()) return map.status();
  auto task = TaskFromProto("spec.task", spec.task(), *map);
  if (!task.ok()) return task.status();
  auto env = Environment::Create(*map, *task);
  if (!env.ok()) return env.status();
  JobInputs inputs;
  inputs.env = std::make_unique<Environment>(*std::move(env));
  for (const std::string& name : spec.candidate_policies()) {
    auto id = ParsePolicyName("candidate", name);
    if (!id.ok()) return id.status();
    auto bytes = store.GetPolicyTable(*id);
    if (!bytes.ok()) {
      return absl::Status(bytes.status().code(),
                          absl::StrCat("candidate ", name, ": ", bytes.status().message()));
    }
    auto q = DecodeQTableBinary(*bytes);
    if (!q.ok()) return q.status();
    inputs.candidates.push_back(*std::move(q));
  }
  return inputs;
}

}  // namespace

void RunJob(Store& store, StreamRegistry& streams, int64_t job_id, JobControl& control) {
  auto loaded = store.GetJob(job_id);
  auto durable = store.LastSequence(job_id);
  if (!loaded.ok() || !durable.ok()) {
    LogError(absl::StrCat("jobs/", job_id, ": cannot load: ",
                          (loaded.ok() ? durable.status() : loaded.status()).ToString()));
    return;
  }
  pb::Job job = *std::move(loaded);
  const pb::JobSpec& spec = job.spec();
  std::shared_ptr<JobStream> stream = streams.Create(job_id, *durable);
  EventSink sink(store, *stream, job, *durable);
  const auto finish = [&](pb::JobState state, absl::string_view reason, const pb::Policy* policy,
                          const std::string* q_binary) {
    // Trial events first, so a failure to add the policy loses none of them.
    absl::Status s = sink.Flush();
    job.set_state(state);
    *job.mutable_end_time() = Now();
    sink.Emit(StateEvent(state, reason));
    if (s.ok()) s = sink.Flush(policy, q_binary);
    if (!s.ok() && policy != nullptr) {
      // The policy could not join the library (say its id was taken
      // meanwhile): the job fails and says why.
      sink.DropPending();
      job.set_state(pb::FAILED);
      job.clear_result();
      job.set_error(absl::StrCat("storing the learned policy: ", s.message()));
      sink.Emit(StateEvent(pb::FAILED, job.error()));
      s = sink.Flush();
    }
    if (!s.ok())
      LogError(absl::StrCat(job.name(), ": cannot store the end of the job: ", s.ToString()));
  };

  job.set_state(pb::RUNNING);
  if (!job.has_start_time()) *job.mutable_start_time() = Now();
  sink.Emit(StateEvent(pb::RUNNING, ""));

  auto inputs = LoadInputs(store, spec);
  if (!inputs.ok()) {
    job.set_error(std::string(inputs.status().message()));
    finish(pb::FAILED, inputs.status().message(), nullptr, nullptr);
  } else {
    PolicyReuseConfig config;
    config.learning = {spec.alpha().value(), spec.gamma().value(), spec.horizon().value()};
    config.psi = spec.psi().value();
    config.upsilon = spec.upsilon().value();
    config.selection_trials = spec.selection_trials().value();
    config.reuse_trials = spec.reuse_trials().value();
    std::vector<const QTable*> candidates;
    for (const QTable& q : inputs->candidates) candidates.push_back(&q);
    JobObserver observer(sink, job, control);
    if (!candidates.empty()) {
      observer.set_trials_per_candidate(config.selection_trials /
                                        static_cast<int>(candidates.size()));
    }
    job.clear_result();
    Rng rng = MakeRng(spec.seed().value(), 0);
    auto result = RunPolicyReuse(*inputs->env, candidates, config, rng, &observer);
    if (!result.ok() || !observer.error().ok()) {
      const absl::Status& s = result.ok() ? observer.error() : result.status();
      job.set_error(std::string(s.message()));
      finish(pb::FAILED, s.message(), nullptr, nullptr);
    } else if (result->cancelled && control.cancel.load()) {
      finish(pb::CANCELLED, "cancelled by request", nullptr, nullptr);
    } else if (result->cancelled) {
      // Shutting down: store what we have and leave the job RUNNING, so the
      // next start resumes it.
      if (absl::Status s = sink.Flush(); !s.ok())
        LogError(absl::StrCat(job.name(), ": ", s.ToString()));
    } else {
      Rng test_rng = MakeRng(spec.seed().value(), 1);
      const GreedyTest test =
          TestGreedy(*inputs->env, result->learned, config.learning, kPolicyTestTrials, test_rng);
      pb::JobResult* r = job.mutable_result();
      r->set_average_gain(observer.average_gain(static_cast<int>(result->trials.size())));
      r->set_test_gain(test.mean_gain);
      r->set_test_steps(test.mean_steps);
      pb::Policy policy;
      std::string q_binary;
      if (!spec.skip_library()) {
        q_binary = EncodeQTableBinary(result->learned);
        policy.set_name(
            PolicyName(spec.policy_id().empty() ? absl::StrCat("job-", job_id) : spec.policy_id()));
        policy.set_domain(spec.domain());
        *policy.mutable_task() = spec.task();
        policy.set_display_name(spec.policy_display_name());
        *policy.mutable_labels() = spec.policy_labels();
        pb::Provenance* p = policy.mutable_provenance();
        p->set_job(job.name());
        p->set_seed(spec.seed().value());
        pb::LearningParameters* lp = p->mutable_parameters();
        lp->set_alpha(spec.alpha().value());
        lp->set_gamma(spec.gamma().value());
        lp->set_horizon(spec.horizon().value());
        lp->set_psi(spec.psi().value());
        lp->set_upsilon(spec.upsilon().value());
        policy.set_measured_gain(test.mean_gain);
        policy.set_num_states(result->learned.num_states());
        policy.set_checksum(Crc32(q_binary));
        *policy.mutable_create_time() = Now();
        r->set_learned_policy(policy.name());
      }
      pb::JobEvent completed;
      *completed.mutable_completed() = *r;
      sink.Emit(std::move(completed));
      finish(pb::SUCCEEDED, "", spec.skip_library() ? nullptr : &policy,
             spec.skip_library() ? nullptr : &q_binary);
    }
  }
  stream->Finish();
  streams.Remove(job_id);
}

}  // namespace policy_reuse::server
