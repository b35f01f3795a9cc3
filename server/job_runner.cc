#include "server/job_runner.h"

#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/time/clock.h"
#include "common/environment.h"
#include "common/evaluation.h"
#include "common/gain_stats.h"
#include "common/library_decision.h"
#include "common/policy_codec.h"
#include "common/policy_reuse.h"
#include "common/reuse_method.h"
#include "server/event_sink.h"
#include "server/events.h"
#include "server/job_checkpoint.pb.h"
#include "server/log.h"
#include "server/names.h"
#include "server/policy_message.h"
#include "server/similarity_job.h"
#include "server/stored_inputs.h"
#include "server/validation.h"

namespace policy_reuse::server {
namespace {

namespace internal = ::policyreuse::internal;

// The sequence of the first event a run generates itself: 1 is the QUEUED
// event of the submission, 2 the RUNNING event of the first claim.
constexpr int64_t kFirstRunEvent = 3;

pb::Phase ToProto(ReusePhase phase) {
  switch (phase) {
    case ReusePhase::kSelection:
      return pb::PHASE_SELECTION;
    case ReusePhase::kReuse:
      return pb::PHASE_REUSE;
    case ReusePhase::kScratch:
      return pb::PHASE_SCRATCH;
  }
  return pb::PHASE_UNSPECIFIED;
}

// What a run resumes from: the core's checkpoint and the job's own figures.
struct Resume {
  PolicyReuseCheckpoint core;
  internal::JobCheckpoint stored;
};

std::optional<Resume> DecodeCheckpoint(const pb::Job& job, const std::string& bytes) {
  Resume r;
  if (!r.stored.ParseFromString(bytes)) {
    LogWarning(absl::StrCat(job.name(), ": its checkpoint does not parse; starting over"));
    return std::nullopt;
  }
  auto q = DecodeQTableBinary(r.stored.q_table());
  if (!q.ok()) {
    LogWarning(absl::StrCat(job.name(), ": its checkpoint's table is damaged (",
                            q.status().message(), "); starting over"));
    return std::nullopt;
  }
  r.core.trials_done = r.stored.trials_done();
  r.core.similarity.assign(r.stored.similarity().begin(), r.stored.similarity().end());
  r.core.segment_gain = r.stored.segment_gain();
  r.core.learning = *std::move(q);
  r.core.rng_state = r.stored.rng_state();
  return r;
}

class JobObserver final : public PolicyReuseObserver {
 public:
  // `resume`, when given, restores the per-candidate selection sums.
  JobObserver(EventSink& sink, pb::Job& job, const JobControl& control,
              const RunnerOptions& options, double gain_sum, int trials_done,
              const internal::JobCheckpoint* resume)
      : sink_(sink),
        job_(job),
        control_(control),
        options_(options),
        gain_sum_(gain_sum),
        last_checkpoint_trials_(trials_done),
        selection_(job.spec().candidate_policies_size()) {
    if (resume != nullptr &&
        resume->candidate_trials_size() == job.spec().candidate_policies_size() &&
        resume->candidate_gain_sum_size() == resume->candidate_trials_size() &&
        resume->candidate_gain_squares_size() == resume->candidate_trials_size()) {
      for (size_t i = 0; i < selection_.size(); ++i) {
        const int k = static_cast<int>(i);
        selection_[i] =
            GainStats::FromSums(resume->candidate_trials(k), resume->candidate_gain_sum(k),
                                resume->candidate_gain_squares(k));
      }
    }
  }

  bool OnTrial(ReusePhase phase, int candidate, int trial, int phase_trial,
               const TrialOutcome& outcome) override {
    return OnTrialWithChoice(phase, candidate, trial, phase_trial, outcome, nullptr);
  }

  // OnTrial with the policy choice of a PRQ or bandit trial (null for
  // table2 and scratch).
  bool OnTrialWithChoice(ReusePhase phase, int candidate, int trial, int phase_trial,
                         const TrialOutcome& outcome, const EventBatch::Trial::Choice* choice) {
    // One clock read a trial, shared by the event, the flush and the
    // checkpoint decisions; the coarse clock, as it costs a fifth.
    now_ = CoarseNow();
    EventBatch::Trial t;
    t.gain_sum_before = gain_sum_;
    gain_sum_ += outcome.gain;
    t.phase = ToProto(phase);
    if (candidate >= 0) t.candidate_policy = job_.spec().candidate_policies(candidate);
    if (phase == ReusePhase::kSelection && candidate >= 0 &&
        candidate < static_cast<int>(selection_.size())) {
      selection_[candidate].Add(outcome.gain);
    }
    t.trial = trial + 1;
    t.phase_trial = phase_trial + 1;
    t.total_trials = total_trials_;
    t.gain = outcome.gain;
    t.steps = outcome.steps;
    t.reached_goal = outcome.reached_goal;
    t.time_micros = absl::ToUnixMicros(now_);
    t.choice = choice;
    pb::JobProgress* p = job_.mutable_progress();
    // Progress never moves backwards, also while a resumed run catches up.
    if (t.trial > p->trials_done()) {
      p->set_trials_done(t.trial);
      p->set_phase(t.phase);
      p->set_average_gain(RunningAverage(gain_sum_, t.trial));
    }
    sink_.EmitTrial(t);
    if (control_.lease_lost.load()) {
      // Its writes would be refused anyway; stop before trying.
      Check(absl::AbortedError(
          absl::StrCat(job_.name(), ": its lease could not be renewed; nothing more is written")));
      return false;
    }
    // Left to the sink's writer thread: the job runs on while it commits.
    if (sink_.FlushDue(now_) && !Check(sink_.FlushBehind(&cancel_requested_))) return false;
    if (!error_.ok()) return false;
    if (cancelled()) return false;
    if (control_.stop != nullptr && control_.stop->load()) {
      // Stopping: take a checkpoint at the next boundary where one can be
      // taken, if that is within a couple of trials; otherwise (catching
      // up, or at segments too short for one) leave at once and resume
      // from the latest checkpoint.
      stopping_ = true;
      return sink_.caught_up() && !checkpointed_at_stop_ && ++trials_since_stop_ <= 2;
    }
    return true;
  }

  void OnCandidateScored(int candidate, double similarity) override {
    pb::JobEvent e;
    pb::CandidateScore* score = e.mutable_candidate_scored();
    score->set_policy(job_.spec().candidate_policies(candidate));
    score->set_similarity(similarity);
    score->set_trials(job_.result().trials_per_candidate());
    *job_.mutable_result()->add_scores() = *score;
    sink_.Emit(std::move(e));
  }

  void OnSelected(int chosen) override {
    pb::JobEvent e;
    const auto& scores = job_.result().scores();
    *e.mutable_selected() = scores.Get(chosen);
    job_.mutable_result()->set_chosen_policy(scores.Get(chosen).policy());
    sink_.Emit(std::move(e));
  }

  bool WantsCheckpoint(int trials_done) override {
    if (!sink_.caught_up() || !error_.ok()) return false;
    return stopping_ || trials_done - last_checkpoint_trials_ >= options_.checkpoint_trials ||
           now_ >= next_checkpoint_time_;
  }

  void OnCheckpoint(const PolicyReuseCheckpoint& checkpoint) override {
    internal::JobCheckpoint c;
    c.set_sequence(sink_.last_emitted());
    c.set_trials_done(checkpoint.trials_done);
    c.mutable_similarity()->Assign(checkpoint.similarity.begin(), checkpoint.similarity.end());
    c.set_segment_gain(checkpoint.segment_gain);
    c.set_q_table(EncodeQTableBinary(checkpoint.learning));
    c.set_rng_state(checkpoint.rng_state);
    c.set_total_gain(gain_sum_);
    *c.mutable_result() = job_.result();
    for (const GainStats& g : selection_) {
      c.add_candidate_trials(g.count());
      c.add_candidate_gain_sum(g.sum());
      c.add_candidate_gain_squares(g.sum_squares());
    }
    const std::string bytes = c.SerializeAsString();
    const absl::Status s = sink_.Flush(&cancel_requested_, &bytes);
    last_checkpoint_trials_ = checkpoint.trials_done;
    next_checkpoint_time_ = absl::Now() + options_.checkpoint_interval;
    if (stopping_) {
      // Leaving either way; a failed checkpoint only means the next start
      // resumes from the one before, and the job stays RUNNING for it.
      checkpointed_at_stop_ = true;
      if (!s.ok()) LogWarning(absl::StrCat(job_.name(), ": checkpoint at stop: ", s.message()));
      return;
    }
    Check(s);
  }

  bool cancelled() const { return control_.cancel.load() || cancel_requested_; }
  // table2: each candidate's selection trials so far.
  const std::vector<GainStats>& selection() const { return selection_; }
  EventSink& sink() { return sink_; }
  double gain_sum() const { return gain_sum_; }
  const absl::Status& error() const { return error_; }

 private:
  bool Check(const absl::Status& s) {
    if (!s.ok() && error_.ok()) error_ = s;
    return s.ok();
  }

  EventSink& sink_;
  pb::Job& job_;
  const JobControl& control_;
  const RunnerOptions& options_;
  double gain_sum_;
  int last_checkpoint_trials_;
  const int32_t total_trials_ = job_.spec().total_trials().value();
  absl::Time now_ = absl::Now();  // Of the latest trial.
  absl::Time next_checkpoint_time_ = now_ + options_.checkpoint_interval;
  bool cancel_requested_ = false;
  bool stopping_ = false;
  bool checkpointed_at_stop_ = false;
  int trials_since_stop_ = 0;
  absl::Status error_;
  std::vector<GainStats> selection_;
};

ReusePhase FromMethodPhase(MethodPhase phase) {
  switch (phase) {
    case MethodPhase::kSelection:
      return ReusePhase::kSelection;
    case MethodPhase::kReuse:
      return ReusePhase::kReuse;
    case MethodPhase::kScratch:
      return ReusePhase::kScratch;
  }
  return ReusePhase::kScratch;
}

// Runs a ReuseMethod's trials through a JobObserver, so that prq and bandit
// jobs stream, flush, cancel and stop as table2 jobs do (they take no
// checkpoint: see RunJob).
class MethodJobObserver final : public MethodObserver {
 public:
  explicit MethodJobObserver(JobObserver& job) : job_(job) {}

  bool OnTrial(const MethodTrial& trial) override {
    if (trial.phase != phase_ || trial.policy != policy_) phase_trial_ = 0;
    phase_ = trial.phase;
    policy_ = trial.policy;
    // The policy choice, stored compactly by the batch: W before this trial
    // is kept here (only the acting policy's changes per trial), so a
    // trial costs O(1) whatever the number of candidates.
    if (w_before_.size() != trial.w.size()) w_before_.assign(trial.w.size(), 0.0);
    const int slot =
        trial.policy == kNewPolicy ? static_cast<int>(trial.w.size()) - 1 : trial.policy;
    EventBatch::Trial::Choice choice;
    choice.policy = slot;
    choice.w = trial.w[slot];
    choice.tau = trial.tau;
    choice.w_before = w_before_;
    choice.live = trial.live;
    choice.live_version = trial.live_version;
    const bool go_on = job_.OnTrialWithChoice(FromMethodPhase(trial.phase), trial.policy,
                                              trial.trial, phase_trial_++, trial.outcome, &choice);
    w_before_[slot] = trial.w[slot];
    return go_on;
  }

 private:
  JobObserver& job_;
  std::vector<double> w_before_;  // W of policies 0..n before the next trial.
  MethodPhase phase_ = MethodPhase::kScratch;
  int policy_ = kNewPolicy - 1;
  int phase_trial_ = 0;
};

void FillReport(const std::string& policy, double w, const GainStats& stats, bool chosen,
                pb::CandidateReport* out) {
  out->set_policy(policy);
  out->set_w(w);
  out->set_trials(stats.count());
  const Interval i = stats.Interval95();
  out->set_w_low(i.low);
  out->set_w_high(i.high);
  out->set_chosen(chosen);
}

void FillReport(const std::string& policy, const PolicyReport& r, bool chosen,
                pb::CandidateReport* out) {
  out->set_policy(policy);
  out->set_w(r.w);
  out->set_trials(r.trials);
  out->set_w_low(r.interval95.low);
  out->set_w_high(r.interval95.high);
  out->set_dropped_after_round(r.dropped_after_round);
  out->set_chosen(chosen);
}

pb::LibraryRule ToProto(LibraryRule rule) {
  switch (rule) {
    case LibraryRule::kAlways:
      return pb::LIBRARY_RULE_ALWAYS;
    case LibraryRule::kNever:
      return pb::LIBRARY_RULE_NEVER;
    case LibraryRule::kNovel:
      return pb::LIBRARY_RULE_NOVEL;
  }
  return pb::LIBRARY_RULE_UNSPECIFIED;
}

pb::LibraryDecision ToProto(const LibraryDecision& d, const pb::JobSpec& spec) {
  pb::LibraryDecision out;
  out.set_rule(ToProto(d.rule));
  out.set_keep(d.keep);
  out.set_delta(d.delta);
  out.set_max_past_w(d.max_past_w);
  if (d.max_past >= 0 && d.max_past < spec.candidate_policies_size())
    out.set_max_past_policy(spec.candidate_policies(d.max_past));
  out.set_w_omega(d.w_omega);
  out.set_threshold(d.threshold);
  out.set_reason(d.reason);
  return out;
}

// Everything a job needs from the store, loaded up front.
struct JobInputs {
  std::unique_ptr<Environment> env;
  std::vector<std::shared_ptr<const QTable>> candidates;
};

absl::StatusOr<JobInputs> LoadInputs(Store& store, PolicyTableCache& tables,
                                     const pb::JobSpec& spec) {
  auto map = LoadDomainMap(store, spec);
  if (!map.ok()) return map.status();
  auto task = TaskFromProto("spec.task", spec.task(), *map);
  if (!task.ok()) return task.status();
  auto env = Environment::Create(*map, *task);
  if (!env.ok()) return env.status();
  JobInputs inputs;
  inputs.env = std::make_unique<Environment>(*std::move(env));
  auto candidates = LoadPolicies(store, tables, spec.candidate_policies(), "candidate");
  if (!candidates.ok()) return candidates.status();
  for (StoredPolicy& candidate : *candidates)
    inputs.candidates.push_back(std::move(candidate.table));
  return inputs;
}

}  // namespace

void RunJob(Store& store, StreamRegistry& streams, PolicyTableCache& tables,
            Store::ClaimedJob claimed, JobControl& control, const RunnerOptions& options) {
  pb::Job job = std::move(claimed.job);
  auto id = ParseJobName("name", job.name());
  if (!id.ok()) return;
  const pb::JobSpec& spec = job.spec();
  const bool similarity = spec.has_similarity();
  // A similarity job loads its own (similarity_job.h).
  auto inputs =
      similarity ? absl::StatusOr<JobInputs>(JobInputs{}) : LoadInputs(store, tables, spec);
  const PolicyReuseConfig config = PolicyReuseConfigOf(spec);
  // Only table2 and scratch take checkpoints (prq, bandit and similarity
  // jobs start over).
  const bool checkpointed = !similarity && spec.method() != pb::REUSE_METHOD_PRQ &&
                            spec.method() != pb::REUSE_METHOD_BANDIT;
  std::optional<Resume> resume;
  if (claimed.checkpoint && checkpointed) resume = DecodeCheckpoint(job, *claimed.checkpoint);
  if (resume && inputs.ok()) {
    const absl::Status fits =
        CheckCheckpoint(resume->core, static_cast<int>(inputs->candidates.size()), config,
                        inputs->env->num_states());
    if (!fits.ok()) {
      LogWarning(absl::StrCat(job.name(), ": ", fits.message(), "; starting over"));
      resume.reset();
    }
  }

  std::shared_ptr<JobStream> stream = streams.Open(*id, job.name(), claimed.last_sequence);
  // Tells watchers of the queued job that the claim's event is stored.
  stream->Advance(claimed.last_sequence);
  EventSink sink(store, streams, stream, job, claimed.lease,
                 resume ? resume->stored.sequence() + 1 : kFirstRunEvent, claimed.last_sequence,
                 options.events);

  // On a shared store, a read or write that could not reach the database
  // for the whole retry window (it is down, or this replica is cut off from
  // it) stops the run without ending the job: once its lease expires, a
  // replica that reaches the database resumes it from its checkpoint.
  // Ending it FAILED would lose an accepted job to an outage. (One server's
  // SQLite file has no one else to resume it, so there it ends FAILED.)
  const auto left_for_later = [&](const absl::Status& s) {
    if (!store.shared() || !absl::IsUnavailable(s)) return false;
    LogWarning(absl::StrCat(job.name(), ": the database is out of reach (", s.message(),
                            "); its run here stops, and a replica resumes it from its checkpoint "
                            "once its lease expires"));
    return true;
  };

  // Ends the job; falls back to CANCELLED when a cancel was requested
  // meanwhile and to FAILED when the policy's id is taken, and retries what
  // may pass (a busy or full disk). A job whose end cannot be stored stays
  // RUNNING in the store, to be resumed at the next start. `why` is the
  // reason of the state change; for a failed job also Job.error.
  bool ended = false;
  const auto end = [&](pb::JobState state, absl::Status why, const pb::Policy* policy,
                       const std::string* q_binary) {
    control.ending.store(true);
    for (int retries = 0;;) {
      job.set_state(state);
      *job.mutable_end_time() = Now();
      if (state == pb::JOB_STATE_FAILED) *job.mutable_error() = ErrorProto(why);
      if (state != pb::JOB_STATE_SUCCEEDED) job.clear_result();  // SUCCEEDED only, as the API says.
      if (state == pb::JOB_STATE_SUCCEEDED) {
        pb::JobEvent completed;
        *completed.mutable_completed() = job.result();
        sink.EmitFinal(std::move(completed));
      }
      sink.EmitFinal(StateEvent(state, why.message()));
      const absl::Status s = sink.Finish(policy, q_binary);
      if (s.ok()) {
        ended = true;
        return;
      }
      sink.DropFinal();
      if (absl::IsAborted(s)) {
        LogWarning(absl::StrCat(job.name(), ": stale run stops: ", s.message()));
        return;
      }
      if (absl::IsCancelled(s)) {
        state = pb::JOB_STATE_CANCELLED;
        why = absl::CancelledError("cancelled by request");
        policy = nullptr;
        q_binary = nullptr;
      } else if (absl::IsAlreadyExists(s) && policy != nullptr) {
        state = pb::JOB_STATE_FAILED;
        why = absl::AlreadyExistsError(absl::StrCat("storing the learned policy: ", s.message()));
        policy = nullptr;
        q_binary = nullptr;
      } else if (++retries <= 5) {
        LogWarning(
            absl::StrCat(job.name(), ": storing its end failed (", s.message(), "); retrying"));
        absl::SleepFor(absl::Milliseconds(200) * retries);
      } else {
        LogError(absl::StrCat(job.name(), ": cannot store the end of the job: ", s.ToString(),
                              "; it resumes at the next start"));
        return;
      }
    }
  };

  if (similarity) {
    const SimilarityRunEnd run = MeasureSimilarity(store, tables, job, sink, control);
    switch (run.kind) {
      case SimilarityRunEnd::kSucceeded:
        end(pb::JOB_STATE_SUCCEEDED, absl::OkStatus(), nullptr, nullptr);
        break;
      case SimilarityRunEnd::kCancelled:
        end(pb::JOB_STATE_CANCELLED, absl::CancelledError("cancelled by request"), nullptr,
            nullptr);
        break;
      case SimilarityRunEnd::kStopped:
        break;  // Left RUNNING, to start over at the next start.
      case SimilarityRunEnd::kFailed:
        if (absl::IsAborted(run.error)) {
          LogWarning(absl::StrCat(job.name(), ": stale run stops: ", run.error.message()));
        } else if (!left_for_later(run.error)) {
          end(pb::JOB_STATE_FAILED, run.error, nullptr, nullptr);
        }
        break;
    }
  } else if (!inputs.ok()) {
    if (!left_for_later(inputs.status())) {
      end(pb::JOB_STATE_FAILED, inputs.status(), nullptr, nullptr);
    }
  } else {
    std::vector<const QTable*> candidates;
    for (const auto& q : inputs->candidates) candidates.push_back(q.get());
    const int n = static_cast<int>(candidates.size());
    if (resume) {
      *job.mutable_result() = resume->stored.result();
    } else {
      job.clear_result();
    }
    if (checkpointed) {
      job.mutable_result()->set_trials_per_candidate(n > 0 ? config.selection_trials / n : 0);
      job.mutable_result()->set_reuse_phase_trials(
          config.reuse_trials + (n > 0 ? config.selection_trials % n : config.selection_trials));
    }
    JobObserver observer(sink, job, control, options, resume ? resume->stored.total_gain() : 0.0,
                         resume ? resume->core.trials_done : 0, resume ? &resume->stored : nullptr);
    Rng rng = MakeRng(spec.seed().value(), 0);
    // What the method reported, for the result and the library decision.
    std::optional<MethodRunResult> method_run;
    absl::StatusOr<PolicyReuseResult> result = absl::UnknownError("not run");
    if (checkpointed) {
      // table2 (and scratch, Table 2 with n = 0): RunPolicyReuse itself, with
      // checkpoints, bit for bit as before.
      result = RunPolicyReuse(*inputs->env, candidates, config, rng, &observer,
                              resume ? &resume->core : nullptr);
    } else {
      // prq and bandit through the ReuseMethod interface. They take no
      // checkpoint: a resumed job starts over from trial 1 with the same
      // seed, so it regenerates (and the sink drops) what was stored and
      // ends with the result of an uninterrupted run.
      MethodJobObserver adapter(observer);
      auto method = MakeMethod(MethodConfigOf(spec));
      absl::StatusOr<MethodRunResult> run =
          method.ok() ? (*method)->Run(*inputs->env, candidates, rng, &adapter)
                      : absl::StatusOr<MethodRunResult>(method.status());
      if (!run.ok()) {
        result = run.status();
      } else {
        PolicyReuseResult r;
        r.learned = run->learned;
        r.cancelled = run->cancelled;
        result = std::move(r);
        method_run = *std::move(run);
      }
    }
    if (!result.ok() || !observer.error().ok()) {
      const absl::Status& s = result.ok() ? observer.error() : result.status();
      if (absl::IsAborted(s)) {
        LogWarning(absl::StrCat(job.name(), ": stale run stops: ", s.message()));
      } else if (!left_for_later(s)) {
        end(pb::JOB_STATE_FAILED, s, nullptr, nullptr);
      }
    } else if (observer.cancelled()) {
      // Also a cancel that came after the last trial: a job whose cancel
      // was accepted never ends SUCCEEDED.
      end(pb::JOB_STATE_CANCELLED, absl::CancelledError("cancelled by request"), nullptr, nullptr);
    } else if (result->cancelled) {
      // Shutting down: store what we have and leave the job RUNNING, so the
      // next start resumes it (from the checkpoint taken on the way out).
      bool cancel_requested = false;
      if (absl::Status s = sink.Flush(&cancel_requested); !s.ok())
        LogError(absl::StrCat(job.name(), ": ", s.ToString()));
    } else {
      Rng test_rng = MakeRng(spec.seed().value(), 1);
      const GreedyTest test =
          TestGreedy(*inputs->env, result->learned, config.learning, kPolicyTestTrials, test_rng);
      pb::JobResult* r = job.mutable_result();
      r->set_average_gain(observer.gain_sum() / spec.total_trials().value());
      r->set_test_gain(test.mean_gain);
      r->set_test_steps(test.mean_steps);
      r->set_method(spec.method() == pb::REUSE_METHOD_UNSPECIFIED
                        ? (n > 0 ? pb::REUSE_METHOD_TABLE2 : pb::REUSE_METHOD_SCRATCH)
                        : spec.method());
      r->clear_candidates();
      LibraryDecision decision;
      const LibraryConfig library = LibraryConfigOf(spec);
      if (method_run) {
        // prq, bandit: the method's own reports; W_Omega is Pi_Omega's.
        r->clear_scores();
        const int chosen = method_run->chosen;
        for (int i = 0; i < n; ++i) {
          const PolicyReport& c = method_run->candidates[i];
          FillReport(spec.candidate_policies(i), c, i == chosen, r->add_candidates());
          pb::CandidateScore* score = r->add_scores();
          score->set_policy(spec.candidate_policies(i));
          score->set_similarity(c.w);
          score->set_trials(c.trials);
        }
        FillReport("", method_run->new_policy, false, r->mutable_new_policy());
        if (chosen >= 0 && chosen < n) r->set_chosen_policy(spec.candidate_policies(chosen));
        for (const pb::CandidateScore& score : r->scores()) {
          pb::JobEvent e;
          *e.mutable_candidate_scored() = score;
          sink.Emit(std::move(e));
        }
        if (chosen >= 0 && chosen < n) {
          pb::JobEvent e;
          *e.mutable_selected() = r->scores(chosen);
          sink.Emit(std::move(e));
        }
        decision = DecideLibraryForRun(library, *method_run);
      } else {
        // table2, scratch: W_i from the selection, W_Omega the greedy test.
        std::vector<double> past_w;
        for (int i = 0; i < n && i < r->scores_size(); ++i) {
          const pb::CandidateScore& score = r->scores(i);
          FillReport(score.policy(), score.similarity(), observer.selection()[i],
                     score.policy() == r->chosen_policy(), r->add_candidates());
          past_w.push_back(score.similarity());
        }
        if (n == 0) {
          pb::CandidateReport* self = r->mutable_new_policy();
          self->set_w(r->average_gain());
          self->set_trials(spec.total_trials().value());
        }
        decision = DecideLibrary(library, past_w, test.mean_gain);
      }
      if (spec.skip_library()) {
        decision.keep = false;
        decision.reason = absl::StrCat("spec.skip_library is set; ", decision.reason);
      }
      *r->mutable_library_decision() = ToProto(decision, spec);
      if (!decision.keep) {
        end(pb::JOB_STATE_SUCCEEDED, absl::OkStatus(), nullptr, nullptr);
      } else {
        const std::string q_binary = EncodeQTableBinary(result->learned);
        pb::Policy policy =
            NewPolicyMessage(DescribeLearned(spec), result->learned, q_binary, test.mean_gain);
        *policy.mutable_provenance() = ProvenanceOf(job);
        *policy.mutable_library_decision() = r->library_decision();
        r->set_learned_policy(policy.name());
        end(pb::JOB_STATE_SUCCEEDED, absl::OkStatus(), &policy, &q_binary);
      }
    }
  }
  // A job left RUNNING (shutdown, a stale run) keeps its stream and its
  // watchers: they follow the job wherever it goes on (on a shared store the
  // scheduler's change feed advances the stream), or until the server ends
  // their calls.
  if (ended) {
    streams.FinishLater(stream, job.last_sequence());
    streams.Remove(*id, stream.get());
  }
}

}  // namespace policy_reuse::server
