// A run of consecutive events of one job, in the compact form the server
// stores (one row per batch) and publishes to watchers.
//
// Clients always see one policyreuse.v1.JobEvent per sequence number; a
// batch only changes how they are kept. Trials, nearly all of a job's
// events, are held in columns (gain, steps, reached_goal, time delta): about
// 12 bytes a trial instead of the ~72 of a serialized JobEvent, and
// appending one is a few vector pushes, so recording them costs the job
// little. Other events are kept whole.
//
// Thread-safety: not synchronized. A batch that has been published is never
// modified again (JobStream shares it as const).
#ifndef POLICY_REUSE_SERVER_EVENT_BATCH_H_
#define POLICY_REUSE_SERVER_EVENT_BATCH_H_

#include <cstdint>
#include <limits>
#include <span>
#include <string>
#include <vector>

#include "absl/functional/function_ref.h"
#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "absl/time/time.h"
#include "policyreuse/v1/policy_reuse.pb.h"
#include "server/event_batch.pb.h"

namespace policy_reuse::server {

// The running average of a job's trials: the same operations wherever it is
// computed (the job's progress, and every trial event rebuilt from a
// batch), so both give the same bits.
inline double RunningAverage(double gain_sum, int32_t trials) { return gain_sum / trials; }

class EventBatch {
 public:
  // An empty batch whose first event will have `first_sequence`. A run of
  // trials reserves room for `expected_trials` at once.
  explicit EventBatch(int64_t first_sequence, int64_t expected_trials = 0)
      : first_(first_sequence), expected_trials_(expected_trials) {}

  EventBatch(const EventBatch& other) { *this = other; }
  EventBatch(EventBatch&& other) noexcept { *this = std::move(other); }
  EventBatch& operator=(const EventBatch& other);
  EventBatch& operator=(EventBatch&& other) noexcept;

  // The events given, which must be numbered consecutively (DATA_LOSS
  // otherwise).
  static absl::StatusOr<EventBatch> Of(const std::vector<policyreuse::v1::JobEvent>& events);
  // A stored row: `bytes` from Encode, holding first..last (DATA_LOSS when
  // they do not parse or do not hold exactly those events).
  static absl::StatusOr<EventBatch> Decode(int64_t first_sequence, int64_t last_sequence,
                                           absl::string_view bytes);

  int64_t first_sequence() const { return first_; }
  int64_t last_sequence() const { return first_ + size_ - 1; }  // first - 1 when empty.
  int64_t size() const { return size_; }
  bool empty() const { return size_ == 0; }

  // Appends `event` as the next sequence number (its job and sequence
  // fields are not kept; Expand fills them in).
  void Append(policyreuse::v1::JobEvent event);

  struct Trial {
    policyreuse::v1::Phase phase = policyreuse::v1::PHASE_UNSPECIFIED;
    absl::string_view candidate_policy;  // Empty from scratch.
    int32_t trial = 0;                   // 1..K.
    int32_t phase_trial = 0;
    int32_t total_trials = 0;
    double gain = 0;
    // The sum of the gains of trials 1..trial-1: the event's average_gain is
    // RunningAverage(gain_sum_before + gain, trial).
    double gain_sum_before = 0;
    int32_t steps = 0;
    bool reached_goal = false;
    int64_t time_micros = 0;  // Since the Unix epoch.

    // PRQ and bandit jobs: how the trial's policy was chosen (TrialEvent's
    // choice). Stored compactly (event_batch.proto's TrialChoices): per
    // trial only the acting policy's W and tau; the spans are read only
    // when the batch needs a snapshot, once per batch and when `live`
    // changes.
    struct Choice {
      int32_t policy = 0;  // 0..n-1 a candidate, n Pi_Omega.
      double w = 0;        // The acting policy's W after the trial.
      // The softmax's tau; NaN when the choice was not drawn.
      double tau = std::numeric_limits<double>::quiet_NaN();
      std::span<const double> w_before;  // W of policies 0..n before the trial.
      std::span<const int> live;         // MethodTrial::live, and its version.
      int64_t live_version = 0;
    };
    const Choice* choice = nullptr;  // Not owned; null for other methods.
  };
  // Appends a trial event as the next sequence number.
  void AppendTrial(const Trial& trial);

  // Calls `fn` with each event whose sequence is > `after`, in order, in
  // full (job name and sequence filled in). The event passed is reused
  // between calls: copy what you keep.
  void ForEachAfter(const std::string& job_name, int64_t after,
                    absl::FunctionRef<void(const policyreuse::v1::JobEvent&)> fn) const;
  // The same events, copied into `out`.
  void ExpandAfter(const std::string& job_name, int64_t after,
                   std::vector<policyreuse::v1::JobEvent>* out) const;

  // The row's bytes (see event_batch.proto).
  std::string Encode() const { return entries_.SerializeAsString(); }

 private:
  // Points open_run_ at this batch's own last run, after a copy or move.
  void ReopenLastRun(bool was_open);

  int64_t first_ = 1;
  int64_t size_ = 0;
  int64_t expected_trials_ = 0;
  policyreuse::internal::StoredEvents entries_;
  // The run the next trial may extend (the last entry, or null), and what
  // that trial must be to extend it.
  policyreuse::internal::TrialRun* open_run_ = nullptr;
  int32_t next_trial_ = 0;
  int32_t next_phase_trial_ = 0;
  int64_t last_time_micros_ = 0;
  // Choices: whether a run of this batch has stored the W snapshot, and the
  // live version its latest run holds.
  bool has_choices_ = false;
  int64_t live_version_ = -1;
};

}  // namespace policy_reuse::server

#endif  // POLICY_REUSE_SERVER_EVENT_BATCH_H_
