// EventBatch: the stored form of a job's events gives back exactly the
// events that went in, one per sequence number, and is much smaller than
// one serialized JobEvent per row.
#include "server/event_batch.h"

#include <algorithm>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/time/time.h"
#include "common/softmax.h"
#include "gtest/gtest.h"

namespace policy_reuse::server {
namespace {

namespace pb = ::policyreuse::v1;

pb::JobEvent Scored(const std::string& policy, double similarity) {
  pb::JobEvent e;
  e.mutable_candidate_scored()->set_policy(policy);
  e.mutable_candidate_scored()->set_similarity(similarity);
  *e.mutable_time() = google::protobuf::Timestamp();
  e.mutable_time()->set_seconds(1700000000);
  return e;
}

// Trials 1..n of a job as its observer computes them: gains, their running
// sum and average.
struct Made {
  EventBatch batch{3};
  std::vector<double> averages;
};

Made MakeTrials(int n, int switch_at) {
  Made m;
  double sum = 0;
  const absl::Time t0 = absl::FromUnixMicros(1700000000123456);
  for (int i = 1; i <= n; ++i) {
    EventBatch::Trial t;
    t.phase = i <= switch_at ? pb::PHASE_SELECTION : pb::PHASE_REUSE;
    t.candidate_policy = i <= switch_at ? "policies/pi1" : "";
    t.trial = i;
    t.phase_trial = i <= switch_at ? i : i - switch_at;
    t.total_trials = n;
    t.gain = 0.95 / (1 + i % 7) + 1e-9 * i;
    t.gain_sum_before = sum;
    sum += t.gain;
    m.averages.push_back(sum / i);
    t.steps = 3 + i % 50;
    t.reached_goal = i % 3 != 0;
    t.time_micros = absl::ToUnixMicros(t0 + absl::Microseconds(i * 3));
    m.batch.AppendTrial(t);
    if (i == switch_at) m.batch.Append(Scored("policies/pi1", 0.25));
  }
  return m;
}

TEST(EventBatchTest, ExpandsToOneFullEventPerSequenceNumber) {
  Made m = MakeTrials(1000, 400);
  ASSERT_EQ(m.batch.first_sequence(), 3);
  ASSERT_EQ(m.batch.size(), 1001);
  std::vector<pb::JobEvent> events;
  m.batch.ExpandAfter("jobs/7", 0, &events);
  ASSERT_EQ(events.size(), 1001u);
  int trial = 0;
  for (size_t i = 0; i < events.size(); ++i) {
    const pb::JobEvent& e = events[i];
    EXPECT_EQ(e.job(), "jobs/7");
    EXPECT_EQ(e.sequence(), static_cast<int64_t>(3 + i));
    if (!e.has_trial()) {
      EXPECT_EQ(e.candidate_scored().policy(), "policies/pi1");
      EXPECT_EQ(i, 400u);
      continue;
    }
    ++trial;
    const pb::TrialEvent& t = e.trial();
    EXPECT_EQ(t.trial(), trial);
    EXPECT_EQ(t.phase(), trial <= 400 ? pb::PHASE_SELECTION : pb::PHASE_REUSE);
    EXPECT_EQ(t.candidate_policy(), trial <= 400 ? "policies/pi1" : "");
    EXPECT_EQ(t.phase_trial(), trial <= 400 ? trial : trial - 400);
    EXPECT_EQ(t.total_trials(), 1000);
    EXPECT_EQ(t.steps(), 3 + trial % 50);
    EXPECT_EQ(t.reached_goal(), trial % 3 != 0);
    // Bit for bit what the job computed.
    EXPECT_EQ(t.average_gain(), m.averages[trial - 1]) << trial;
    const int64_t micros = 1700000000123456 + trial * 3;
    EXPECT_EQ(e.time().seconds(), micros / 1000000);
    EXPECT_EQ(e.time().nanos(), (micros % 1000000) * 1000);
  }
}

TEST(EventBatchTest, SurvivesEncodingAndResumesAnywhere) {
  Made m = MakeTrials(500, 100);
  const std::string bytes = m.batch.Encode();
  auto decoded = EventBatch::Decode(3, 503, bytes);
  ASSERT_TRUE(decoded.ok()) << decoded.status();
  std::vector<pb::JobEvent> all;
  std::vector<pb::JobEvent> again;
  m.batch.ExpandAfter("jobs/1", 0, &all);
  decoded->ExpandAfter("jobs/1", 0, &again);
  ASSERT_EQ(all.size(), again.size());
  for (size_t i = 0; i < all.size(); ++i) {
    ASSERT_EQ(all[i].SerializeAsString(), again[i].SerializeAsString()) << i;
  }
  for (int64_t after : {2, 3, 102, 103, 104, 250, 502, 503, 900}) {
    std::vector<pb::JobEvent> tail;
    decoded->ExpandAfter("jobs/1", after, &tail);
    const int64_t expected = std::max<int64_t>(0, 503 - std::max<int64_t>(after, 2));
    ASSERT_EQ(static_cast<int64_t>(tail.size()), expected) << after;
    if (!tail.empty()) {
      EXPECT_EQ(tail.front().SerializeAsString(),
                all[tail.front().sequence() - 3].SerializeAsString());
      EXPECT_EQ(tail.front().sequence(), std::max<int64_t>(after, 2) + 1);
    }
  }
}

TEST(EventBatchTest, TrialsTakeFarLessThanAJobEventEach) {
  Made m = MakeTrials(10000, 2500);
  std::vector<pb::JobEvent> events;
  m.batch.ExpandAfter("jobs/123", 0, &events);
  size_t one_per_row = 0;
  for (const auto& e : events) one_per_row += e.ByteSizeLong();
  const size_t batched = m.batch.Encode().size();
  EXPECT_LT(batched, 10000u * 16) << "bytes per trial: " << batched / 10000.0;
  EXPECT_LT(batched * 4, one_per_row);
}

// What the job's sink does at its end: a copy of the pending batch, with
// more appended, leaves the original as it was.
TEST(EventBatchTest, CopiesAndMovesAreIndependent) {
  Made m = MakeTrials(100, 200);  // One open run of trials.
  const std::string before = m.batch.Encode();
  EventBatch copy = m.batch;
  EventBatch::Trial next;
  next.phase = pb::PHASE_SELECTION;
  next.candidate_policy = "policies/pi1";
  next.trial = 101;
  next.phase_trial = 101;
  next.total_trials = 100;
  next.gain = 1;
  copy.AppendTrial(next);
  EXPECT_EQ(m.batch.Encode(), before);
  EXPECT_EQ(copy.size(), m.batch.size() + 1);
  EventBatch moved = std::move(copy);
  next.trial = 102;
  next.phase_trial = 102;
  moved.AppendTrial(next);
  std::vector<pb::JobEvent> events;
  moved.ExpandAfter("jobs/1", 0, &events);
  ASSERT_EQ(events.size(), 102u);
  EXPECT_EQ(events.back().trial().trial(), 102);
  EXPECT_EQ(events.back().sequence(), 104);
  // The appended trials extended the copied run: one run, so they were
  // numbered on from it.
  EXPECT_EQ(events[100].trial().phase_trial(), 101);
  EXPECT_LT(moved.Encode().size(), before.size() + 40);
}

// PRQ-like trials with their choices: policies 0..2 (2 is Pi_Omega) drawn
// in a fixed pattern, tau growing, the live set shrinking at trial 60, and
// the last 20 trials not drawn (a schedule). `expected` gets each trial's
// choice as the job saw it.
EventBatch MakeChoiceTrials(std::vector<pb::PolicyChoice>* expected) {
  EventBatch batch(3);
  std::vector<double> w(3, 0.0), sum(3, 0.0);
  std::vector<int> count(3, 0);
  std::vector<int> live = {0, 1, 2};
  int64_t live_version = 1;
  for (int i = 1; i <= 100; ++i) {
    if (i == 60) live = {1, 2}, ++live_version;
    const int policy = live[(i * 7 / 3) % live.size()];
    const double gain = 0.9 / (1 + (i * 5) % 11);
    EventBatch::Trial t;
    t.phase = pb::PHASE_REUSE;
    t.candidate_policy = policy == 2 ? "" : (policy == 0 ? "policies/a" : "policies/b");
    t.trial = i;
    t.phase_trial = i;
    t.total_trials = 100;
    t.gain = gain;
    t.time_micros = 1700000000123456 + i;
    pb::PolicyChoice c;
    c.set_policy(policy);
    c.mutable_probabilities()->Resize(3, 0.0);
    const bool drawn = i <= 80;
    EventBatch::Trial::Choice choice;
    if (drawn) {
      std::vector<double> live_w, p;
      for (const int j : live) live_w.push_back(w[j]);
      choice.tau = 0.5 * i;
      SoftmaxProbabilities(live_w, choice.tau, p);
      for (size_t a = 0; a < live.size(); ++a) c.set_probabilities(live[a], p[a]);
      c.mutable_tau()->set_value(choice.tau);
    } else {
      c.set_probabilities(policy, 1.0);
    }
    c.mutable_live()->Assign(live.begin(), live.end());
    const std::vector<double> before = w;
    sum[policy] += gain;
    w[policy] = sum[policy] / ++count[policy];
    c.mutable_w()->Assign(w.begin(), w.end());
    choice.policy = policy;
    choice.w = w[policy];
    choice.w_before = before;
    choice.live = live;
    choice.live_version = live_version;
    t.choice = &choice;
    batch.AppendTrial(t);
    expected->push_back(c);
  }
  return batch;
}

TEST(EventBatchTest, ChoicesComeBackBitForBitFromAnywhere) {
  std::vector<pb::PolicyChoice> expected;
  const EventBatch made = MakeChoiceTrials(&expected);
  auto decoded = EventBatch::Decode(made.first_sequence(), made.last_sequence(), made.Encode());
  ASSERT_TRUE(decoded.ok()) << decoded.status();
  for (const EventBatch* batch : {&made, static_cast<const EventBatch*>(&*decoded)}) {
    for (const int64_t after : {int64_t{0}, int64_t{40}, int64_t{64}, int64_t{95}}) {
      std::vector<pb::JobEvent> events;
      batch->ExpandAfter("jobs/1", after, &events);
      ASSERT_EQ(events.size(), static_cast<size_t>(102 - std::max<int64_t>(after, 2)));
      for (const pb::JobEvent& e : events) {
        const size_t k = e.trial().trial() - 1;
        ASSERT_TRUE(e.trial().has_choice()) << k;
        EXPECT_EQ(e.trial().choice().SerializeAsString(), expected[k].SerializeAsString())
            << "trial " << k + 1 << " after " << after << ": " << e.trial().choice().DebugString()
            << " vs " << expected[k].DebugString();
      }
    }
  }
  // The W vector, probabilities and live set are not stored per trial:
  // even with a new run every trial or two (the policy changes), the row
  // is well under the events it holds.
  std::vector<pb::JobEvent> events;
  made.ExpandAfter("jobs/1", 0, &events);
  size_t event_bytes = 0;
  for (const pb::JobEvent& e : events) event_bytes += e.ByteSizeLong();
  EXPECT_LT(made.Encode().size() * 2, event_bytes);
}

TEST(EventBatchTest, DamagedChoicesAreDataLoss) {
  std::vector<pb::PolicyChoice> expected;
  const EventBatch made = MakeChoiceTrials(&expected);
  policyreuse::internal::StoredEvents rows;
  ASSERT_TRUE(rows.ParseFromString(made.Encode()));
  // A policy out of range, and a first run without its snapshot.
  policyreuse::internal::StoredEvents bad = rows;
  bad.mutable_entries(0)->mutable_trials()->mutable_choices()->set_policy(7);
  EXPECT_TRUE(absl::IsDataLoss(
      EventBatch::Decode(made.first_sequence(), made.last_sequence(), bad.SerializeAsString())
          .status()));
  bad = rows;
  bad.mutable_entries(0)->mutable_trials()->mutable_choices()->clear_w_before();
  EXPECT_TRUE(absl::IsDataLoss(
      EventBatch::Decode(made.first_sequence(), made.last_sequence(), bad.SerializeAsString())
          .status()));
  bad = rows;
  bad.mutable_entries(1)->mutable_trials()->mutable_choices()->add_w(0.5);
  EXPECT_TRUE(absl::IsDataLoss(
      EventBatch::Decode(made.first_sequence(), made.last_sequence(), bad.SerializeAsString())
          .status()));
}

TEST(EventBatchTest, DamagedRowsAreDataLoss) {
  Made m = MakeTrials(50, 10);
  const std::string bytes = m.batch.Encode();
  EXPECT_TRUE(absl::IsDataLoss(EventBatch::Decode(3, 60, bytes).status()));  // Holds 51.
  EXPECT_TRUE(absl::IsDataLoss(EventBatch::Decode(3, 53, "\xff\xff\xff").status()));
  // Columns of unequal length.
  policyreuse::internal::StoredEvents broken;
  ASSERT_TRUE(broken.ParseFromString(bytes));
  broken.mutable_entries(0)->mutable_trials()->mutable_steps()->RemoveLast();
  EXPECT_TRUE(absl::IsDataLoss(EventBatch::Decode(3, 53, broken.SerializeAsString()).status()));
  // Events that do not follow each other.
  std::vector<pb::JobEvent> events(2);
  events[0].set_sequence(4);
  events[1].set_sequence(6);
  EXPECT_FALSE(EventBatch::Of(events).ok());
  events[1].set_sequence(5);
  auto of = EventBatch::Of(events);
  ASSERT_TRUE(of.ok());
  EXPECT_EQ(of->first_sequence(), 4);
  EXPECT_EQ(of->last_sequence(), 5);
}

}  // namespace
}  // namespace policy_reuse::server
