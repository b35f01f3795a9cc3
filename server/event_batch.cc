#include "server/event_batch.h"

#include <algorithm>
#include <cmath>
#include <utility>

#include "absl/strings/str_cat.h"
#include "common/softmax.h"

namespace policy_reuse::server {
namespace {

namespace pb = ::policyreuse::v1;
namespace internal = ::policyreuse::internal;

int64_t EntrySize(const internal::StoredEntry& entry) {
  return entry.has_trials() ? entry.trials().gain_size() : 1;
}

// A run whose columns disagree in length cannot be rebuilt.
bool Consistent(const internal::TrialRun& run) {
  const int n = run.gain_size();
  return n > 0 && run.steps_size() == n && run.reached_goal_size() == n &&
         run.time_delta_micros_size() == n;
}

// The choices of a row's runs, in order: `policies` is 0 until the first
// run with choices, which must bring the snapshot (W of every policy and
// the live ones); every policy number must be in range.
bool ConsistentChoices(const internal::TrialChoices& c, int trials, size_t* policies) {
  if (c.w_size() != trials || (c.tau_size() != 0 && c.tau_size() != trials)) return false;
  if (*policies == 0) {
    if (c.w_before_size() == 0 || !c.live_changed()) return false;
    *policies = c.w_before_size();
  } else if (c.w_before_size() != 0 && static_cast<size_t>(c.w_before_size()) != *policies) {
    return false;
  }
  const auto in_range = [&](int64_t k) { return k >= 0 && static_cast<size_t>(k) < *policies; };
  if (!in_range(c.policy())) return false;
  return std::all_of(c.live().begin(), c.live().end(), in_range);
}

// Rebuilds TrialEvent.choice trial by trial from a row's TrialChoices.
class ChoiceDecoder {
 public:
  // Takes a run's snapshot and live set, when it has them.
  void StartRun(const internal::TrialChoices& c) {
    if (c.w_before_size() > 0) w_.assign(c.w_before().begin(), c.w_before().end());
    if (c.live_changed()) live_.assign(c.live().begin(), c.live().end());
  }
  // Trial i of the run: fills `out` when given (the probabilities from W
  // before the trial, as the method computed them), then moves W on.
  void Trial(const internal::TrialChoices& c, int i, pb::PolicyChoice* out) {
    if (out != nullptr) {
      out->set_policy(c.policy());
      out->mutable_probabilities()->Resize(static_cast<int>(w_.size()), 0.0);
      double* p = out->mutable_probabilities()->mutable_data();
      std::fill(p, p + w_.size(), 0.0);
      if (c.tau_size() > 0) {
        live_w_.resize(live_.size());
        for (size_t a = 0; a < live_.size(); ++a) live_w_[a] = w_[live_[a]];
        SoftmaxProbabilities(live_w_, c.tau(i), drawn_);
        for (size_t a = 0; a < live_.size(); ++a) p[live_[a]] = drawn_[a];
        out->mutable_tau()->set_value(c.tau(i));
      } else {
        p[c.policy()] = 1.0;
        out->clear_tau();
      }
      out->mutable_live()->Assign(live_.begin(), live_.end());
    }
    w_[c.policy()] = c.w(i);
    if (out != nullptr) out->mutable_w()->Assign(w_.begin(), w_.end());
  }

 private:
  std::vector<double> w_;
  std::vector<int> live_;
  std::vector<double> live_w_, drawn_;
};

void SetTime(int64_t micros, google::protobuf::Timestamp* t) {
  t->set_seconds(micros >= 0 ? micros / 1000000 : (micros - 999999) / 1000000);
  t->set_nanos(static_cast<int32_t>((micros - t->seconds() * 1000000) * 1000));
}

}  // namespace

absl::StatusOr<EventBatch> EventBatch::Of(const std::vector<pb::JobEvent>& events) {
  EventBatch batch(events.empty() ? 1 : events.front().sequence());
  for (const pb::JobEvent& e : events) {
    if (e.sequence() != batch.last_sequence() + 1) {
      return absl::DataLossError(
          absl::StrCat("event ", e.sequence(), " does not follow event ", batch.last_sequence()));
    }
    batch.Append(e);
  }
  return batch;
}

absl::StatusOr<EventBatch> EventBatch::Decode(int64_t first_sequence, int64_t last_sequence,
                                              absl::string_view bytes) {
  EventBatch batch(first_sequence);
  if (!batch.entries_.ParseFromArray(bytes.data(), static_cast<int>(bytes.size()))) {
    return absl::DataLossError(
        absl::StrCat("stored events ", first_sequence, "..", last_sequence, " do not parse"));
  }
  size_t policies = 0;  // Of the choices, once the first run with them is seen.
  for (const internal::StoredEntry& entry : batch.entries_.entries()) {
    if (entry.has_trials() ? !Consistent(entry.trials()) ||
                                 (entry.trials().has_choices() &&
                                  !ConsistentChoices(entry.trials().choices(),
                                                     entry.trials().gain_size(), &policies))
                           : !entry.has_event()) {
      return absl::DataLossError(
          absl::StrCat("stored events ", first_sequence, "..", last_sequence, " are damaged"));
    }
    batch.size_ += EntrySize(entry);
  }
  if (batch.last_sequence() != last_sequence) {
    return absl::DataLossError(absl::StrCat("stored events ", first_sequence, "..", last_sequence,
                                            " hold ", batch.size_, " events"));
  }
  return batch;
}

EventBatch& EventBatch::operator=(const EventBatch& other) {
  if (this == &other) return *this;
  first_ = other.first_;
  size_ = other.size_;
  expected_trials_ = other.expected_trials_;
  entries_ = other.entries_;
  next_trial_ = other.next_trial_;
  next_phase_trial_ = other.next_phase_trial_;
  last_time_micros_ = other.last_time_micros_;
  has_choices_ = other.has_choices_;
  live_version_ = other.live_version_;
  ReopenLastRun(other.open_run_ != nullptr);
  return *this;
}

EventBatch& EventBatch::operator=(EventBatch&& other) noexcept {
  if (this == &other) return *this;
  first_ = other.first_;
  size_ = other.size_;
  expected_trials_ = other.expected_trials_;
  entries_ = std::move(other.entries_);
  next_trial_ = other.next_trial_;
  next_phase_trial_ = other.next_phase_trial_;
  last_time_micros_ = other.last_time_micros_;
  has_choices_ = other.has_choices_;
  live_version_ = other.live_version_;
  ReopenLastRun(other.open_run_ != nullptr);
  other.open_run_ = nullptr;
  return *this;
}

void EventBatch::ReopenLastRun(bool was_open) {
  open_run_ = nullptr;
  if (was_open && entries_.entries_size() > 0 && entries_.entries().rbegin()->has_trials()) {
    open_run_ = entries_.mutable_entries()->rbegin()->mutable_trials();
  }
}

void EventBatch::Append(pb::JobEvent event) {
  event.clear_job();
  event.clear_sequence();
  *entries_.add_entries()->mutable_event() = std::move(event);
  open_run_ = nullptr;
  ++size_;
}

namespace {

// Whether `choice` can extend `run`'s choices: the same policy, drawn the
// same way, from the same live policies.
bool SameChoiceRun(const internal::TrialRun& run, const EventBatch::Trial::Choice* choice,
                   int64_t live_version) {
  if (choice == nullptr) return !run.has_choices();
  return run.has_choices() && run.choices().policy() == choice->policy &&
         (run.choices().tau_size() > 0) == !std::isnan(choice->tau) &&
         choice->live_version == live_version;
}

}  // namespace

void EventBatch::AppendTrial(const Trial& trial) {
  internal::TrialRun* run = open_run_;
  if (run == nullptr || trial.trial != next_trial_ || trial.phase_trial != next_phase_trial_ ||
      trial.phase != run->phase() || trial.total_trials != run->total_trials() ||
      trial.candidate_policy != run->candidate_policy() ||
      !SameChoiceRun(*run, trial.choice, live_version_)) {
    run = entries_.add_entries()->mutable_trials();
    run->set_phase(trial.phase);
    run->set_candidate_policy(std::string(trial.candidate_policy));
    run->set_first_trial(trial.trial);
    run->set_first_phase_trial(trial.phase_trial);
    run->set_total_trials(trial.total_trials);
    run->set_gain_sum_before(trial.gain_sum_before);
    run->set_first_time_micros(trial.time_micros);
    last_time_micros_ = trial.time_micros;
    // Room for the rest of the batch at once, for the long runs of table2
    // and scratch. Not for PRQ and bandit trials (with a choice): their
    // policy, and so their run, changes every few trials, and reserving a
    // batch's worth per run would hold megabytes for a few trials.
    const int reserve = trial.choice != nullptr
                            ? 0
                            : static_cast<int>(std::clamp<int64_t>(
                                  std::min<int64_t>(expected_trials_ - size_,
                                                    int64_t{trial.total_trials} - trial.trial + 1),
                                  0, 1 << 16));
    run->mutable_gain()->Reserve(reserve);
    run->mutable_steps()->Reserve(reserve);
    run->mutable_reached_goal()->Reserve(reserve);
    run->mutable_time_delta_micros()->Reserve(reserve);
    if (const Trial::Choice* c = trial.choice; c != nullptr) {
      internal::TrialChoices* choices = run->mutable_choices();
      choices->set_policy(c->policy);
      // The snapshot, once per batch (the runs between are rebuilt in
      // order), and the live policies when they changed.
      if (!has_choices_)
        choices->mutable_w_before()->Assign(c->w_before.begin(), c->w_before.end());
      if (!has_choices_ || c->live_version != live_version_) {
        choices->mutable_live()->Assign(c->live.begin(), c->live.end());
        choices->set_live_changed(true);
      }
      has_choices_ = true;
      live_version_ = c->live_version;
    }
    open_run_ = run;
  }
  if (const Trial::Choice* c = trial.choice; c != nullptr) {
    internal::TrialChoices* choices = run->mutable_choices();
    choices->add_w(c->w);
    if (!std::isnan(c->tau)) choices->add_tau(c->tau);
  }
  run->add_gain(trial.gain);
  run->add_steps(trial.steps);
  run->add_reached_goal(trial.reached_goal);
  // Clocks may step back; a delta never does.
  run->add_time_delta_micros(static_cast<uint32_t>(
      std::clamp<int64_t>(trial.time_micros - last_time_micros_, 0, int64_t{UINT32_MAX})));
  last_time_micros_ = std::max(trial.time_micros, last_time_micros_);
  next_trial_ = trial.trial + 1;
  next_phase_trial_ = trial.phase_trial + 1;
  ++size_;
}

void EventBatch::ForEachAfter(const std::string& job_name, int64_t after,
                              absl::FunctionRef<void(const pb::JobEvent&)> fn) const {
  int64_t sequence = first_;
  pb::JobEvent out;
  ChoiceDecoder choices;
  for (const internal::StoredEntry& entry : entries_.entries()) {
    const int64_t n = EntrySize(entry);
    if (sequence + n - 1 <= after && !(entry.has_trials() && entry.trials().has_choices())) {
      sequence += n;
      continue;
    }
    if (entry.has_event()) {
      out = entry.event();
      out.set_job(job_name);
      out.set_sequence(sequence++);
      fn(out);
      continue;
    }
    const internal::TrialRun& run = entry.trials();
    if (run.has_choices()) choices.StartRun(run.choices());
    out.Clear();
    out.set_job(job_name);
    pb::TrialEvent* t = out.mutable_trial();
    t->set_phase(run.phase());
    t->set_candidate_policy(run.candidate_policy());
    t->set_total_trials(run.total_trials());
    double sum = run.gain_sum_before();
    int64_t micros = run.first_time_micros();
    for (int i = 0; i < run.gain_size(); ++i, ++sequence) {
      sum += run.gain(i);
      micros += run.time_delta_micros(i);
      if (run.has_choices()) {
        // Every trial moves W on, also those not sent.
        choices.Trial(run.choices(), i, sequence <= after ? nullptr : t->mutable_choice());
      }
      if (sequence <= after) continue;
      out.set_sequence(sequence);
      SetTime(micros, out.mutable_time());
      t->set_trial(run.first_trial() + i);
      t->set_phase_trial(run.first_phase_trial() + i);
      t->set_gain(run.gain(i));
      t->set_average_gain(RunningAverage(sum, t->trial()));
      t->set_steps(run.steps(i));
      t->set_reached_goal(run.reached_goal(i));
      fn(out);
    }
  }
}

void EventBatch::ExpandAfter(const std::string& job_name, int64_t after,
                             std::vector<pb::JobEvent>* out) const {
  ForEachAfter(job_name, after, [out](const pb::JobEvent& e) { out->push_back(e); });
}

}  // namespace policy_reuse::server
