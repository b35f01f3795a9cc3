#include "server/http/curve.h"

#include <algorithm>

#include "nlohmann/json.hpp"

namespace policy_reuse::server::http {

namespace pb = policyreuse::v1;

void CurveBuilder::Add(const pb::JobEvent& event) {
  curve_.last_sequence = std::max(curve_.last_sequence, event.sequence());
  if (event.has_candidate_scored()) {
    curve_.scores.push_back(event.candidate_scored());
    return;
  }
  if (event.has_selected()) {
    curve_.selected = event.selected().policy();
    return;
  }
  if (!event.has_trial()) return;
  const pb::TrialEvent& t = event.trial();
  if (width_ == 0) {
    curve_.total_trials = t.total_trials();
    const int64_t total = std::max<int64_t>(t.total_trials(), 1);
    width_ = static_cast<int32_t>(std::max<int64_t>(1, (total + max_buckets_ - 1) / max_buckets_));
  }
  curve_.trials = std::max(curve_.trials, t.trial());
  if (t.phase() == pb::PHASE_SELECTION)
    curve_.selection_end = std::max(curve_.selection_end, t.trial());
  const int32_t index = std::max(0, t.trial() - 1) / width_;
  std::vector<CurveBucket>& buckets = curve_.buckets;
  if (buckets.empty() || (buckets.back().first_trial - 1) / width_ != index) {
    CurveBucket b;
    b.first_trial = t.trial();
    b.min_gain = b.max_gain = t.gain();
    b.mean_gain = 0;
    buckets.push_back(b);
  }
  CurveBucket& b = buckets.back();
  b.last_trial = t.trial();
  b.min_gain = std::min(b.min_gain, t.gain());
  b.max_gain = std::max(b.max_gain, t.gain());
  b.mean_gain += (t.gain() - b.mean_gain) / (t.trial() - b.first_trial + 1);
  b.average_gain = t.average_gain();
  b.phase = t.phase();
}

std::string CurveToJson(const Curve& curve) {
  nlohmann::json out;
  out["trials"] = curve.trials;
  out["totalTrials"] = curve.total_trials;
  out["lastSequence"] = curve.last_sequence;
  out["selected"] = curve.selected;
  out["selectionEnd"] = curve.selection_end;
  nlohmann::json scores = nlohmann::json::array();
  for (const auto& s : curve.scores) {
    scores.push_back(
        {{"policy", s.policy()}, {"similarity", s.similarity()}, {"trials", s.trials()}});
  }
  out["scores"] = std::move(scores);
  nlohmann::json buckets = nlohmann::json::array();
  for (const CurveBucket& b : curve.buckets) {
    buckets.push_back({b.first_trial, b.last_trial, b.min_gain, b.max_gain, b.average_gain,
                       pb::Phase_Name(b.phase), b.mean_gain});
  }
  out["buckets"] = std::move(buckets);
  return out.dump();
}

}  // namespace policy_reuse::server::http
