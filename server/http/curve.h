// A job's learning curve, downsampled for drawing: the gain of every trial
// folded into at most `buckets` consecutive runs of trials, each keeping the
// minimum and maximum gain (so no spike disappears) and the running average
// at its last trial. A 1,000,000-trial job draws as ~1000 buckets, one per
// pixel, instead of a million points.
//
// Thread safety: CurveBuilder is a value type; use one per thread.
#ifndef POLICY_REUSE_SERVER_HTTP_CURVE_H_
#define POLICY_REUSE_SERVER_HTTP_CURVE_H_

#include <cstdint>
#include <string>
#include <vector>

#include "policyreuse/v1/policy_reuse.pb.h"

namespace policy_reuse::server::http {

// Most buckets one curve may ask for.
inline constexpr int kMaxCurveBuckets = 10000;

struct CurveBucket {
  int32_t first_trial = 0;  // 1-based, inclusive.
  int32_t last_trial = 0;
  double min_gain = 0;
  double max_gain = 0;
  double average_gain = 0;  // The running average at last_trial.
  double mean_gain = 0;     // The mean gain of the bucket's trials.
  policyreuse::v1::Phase phase = policyreuse::v1::PHASE_UNSPECIFIED;  // Of last_trial.
};

struct Curve {
  std::vector<CurveBucket> buckets;
  int32_t trials = 0;                                   // Trials seen.
  int32_t total_trials = 0;                             // Trials the job will run (0 when unknown).
  int64_t last_sequence = 0;                            // The last event folded in.
  std::vector<policyreuse::v1::CandidateScore> scores;  // candidate_scored, in order.
  std::string selected;                                 // The chosen policy, once selection ended.
  int32_t selection_end = 0;                            // The last selection trial, once known.
};

// Folds a job's events in sequence order into a curve of at most `buckets`
// buckets (1..kMaxCurveBuckets). Bucket width is trials_total / buckets,
// rounded up, fixed by the first trial event that tells trials_total (so a
// live job's buckets do not move as it grows).
class CurveBuilder {
 public:
  explicit CurveBuilder(int buckets) : max_buckets_(buckets) {}
  void Add(const policyreuse::v1::JobEvent& event);
  const Curve& curve() const { return curve_; }

 private:
  const int max_buckets_;
  int32_t width_ = 0;
  Curve curve_;
};

// {"trials":..,"totalTrials":..,"lastSequence":..,"selected":..,
//  "selectionEnd":..,"scores":[{"policy","similarity","trials"}],
//  "buckets":[[first,last,min,max,avg,phase,mean],...]}
std::string CurveToJson(const Curve& curve);

}  // namespace policy_reuse::server::http

#endif  // POLICY_REUSE_SERVER_HTTP_CURVE_H_
