// The event sink in-process, on a real SQLite file: what a running job's
// events become in the store and on its stream.
#include "server/event_sink.h"

#include <memory>
#include <string>
#include <vector>

#include "absl/time/clock.h"
#include "gtest/gtest.h"
#include "server/events.h"
#include "server/job_stream.h"
#include "server/store.h"
#include "tests/service/store_test_util.h"
#include "tests/support/temp_dir.h"

namespace policy_reuse::server {
namespace {

using ::policy_reuse::testing::QueuedJob;

class EventSinkTest : public ::testing::Test {
 protected:
  void SetUp() override {
    auto store = Store::Open(dir_.path() + "/library.db");
    ASSERT_TRUE(store.ok()) << store.status();
    store_ = *std::move(store);
    bool existed = false;
    auto inserted = store_->InsertJob(QueuedJob(), &existed);
    ASSERT_TRUE(inserted.ok()) << inserted.status();
    id_ = std::stoll(inserted->name().substr(5));
    auto claimed = store_->ClaimJob(id_, "runner-a");
    ASSERT_TRUE(claimed.ok()) << claimed.status();
    claimed_ = *std::move(claimed);
    stream_ = streams_.Open(id_, claimed_.job.name(), claimed_.last_sequence);
  }

  // A sink for a run whose first own event is `next`, with the store
  // holding events up to `stored`.
  std::unique_ptr<EventSink> Sink(pb::Job& job, const JobLease& lease, int64_t next,
                                  int64_t stored) {
    EventSinkOptions options;
    options.batch_events = 4;
    options.flush_interval = absl::InfiniteDuration();
    options.write_inline_when_preempted = false;  // The writer, however loaded the machine.
    return std::make_unique<EventSink>(*store_, streams_, stream_, job, lease, next, stored,
                                       options);
  }

  static EventBatch::Trial TrialWithGain(int trial, double gain) {
    EventBatch::Trial t;
    t.phase = pb::PHASE_SCRATCH;
    t.trial = trial;
    t.phase_trial = trial;
    t.total_trials = 100;
    t.gain = gain;
    return t;
  }

  // Another run takes the job over (a restart re-queued it), so the lease
  // of claimed_ is stale.
  void TakeOverByAnotherRun() {
    ASSERT_TRUE(store_->InterruptRunningJobs().ok());
    auto second = store_->ClaimJob(id_, "runner-b");
    ASSERT_TRUE(second.ok()) << second.status();
  }

  // Ends a stale run as a job would: its end is refused, nothing it wrote
  // is stored (the store still holds `stored` events) or published.
  void ExpectStaleEndRefused(EventSink& stale, pb::Job& job, size_t stored) {
    stale.EmitFinal(StateEvent(pb::JOB_STATE_SUCCEEDED, ""));
    job.set_state(pb::JOB_STATE_SUCCEEDED);
    EXPECT_TRUE(absl::IsAborted(stale.Finish(nullptr, nullptr)));
    EXPECT_EQ(Stored().size(), stored);
    absl::SleepFor(absl::Milliseconds(50));  // Give a wrong delivery time to show.
    EXPECT_EQ(stream_->last_sequence(), claimed_.last_sequence);
  }

  std::vector<pb::JobEvent> Stored() {
    auto events = store_->ReadEvents(id_, 0, 1000);
    EXPECT_TRUE(events.ok()) << events.status();
    return events.ok() ? *events : std::vector<pb::JobEvent>{};
  }

  // The stream's last event once the registry's thread has delivered what
  // was handed to it (within 10 s).
  int64_t PublishedUpTo(int64_t expected) {
    const absl::Time deadline = absl::Now() + absl::Seconds(10);
    while (stream_->last_sequence() < expected && absl::Now() < deadline) {
      absl::SleepFor(absl::Milliseconds(2));
    }
    return stream_->last_sequence();
  }

  testing::TempDir dir_;
  std::unique_ptr<Store> store_;
  StreamRegistry streams_;
  int64_t id_ = 0;
  Store::ClaimedJob claimed_;
  std::shared_ptr<JobStream> stream_;
};

TEST_F(EventSinkTest, NumbersEventsAndPublishesThemOnlyOnceStored) {
  pb::Job job = claimed_.job;
  auto sink = Sink(job, claimed_.lease, 3, claimed_.last_sequence);
  for (int t = 1; t <= 5; ++t) sink->EmitTrial(TrialWithGain(t, 0.1 * t));
  EXPECT_TRUE(sink->FlushDue(absl::Now()));  // 5 >= the batch of 4.
  EXPECT_EQ(sink->last_emitted(), 7);
  // Nothing is stored or published before the flush.
  EXPECT_EQ(Stored().size(), 2u);
  EXPECT_EQ(stream_->last_sequence(), 2);
  bool cancel = true;
  ASSERT_TRUE(sink->Flush(&cancel).ok());
  EXPECT_FALSE(cancel);
  EXPECT_FALSE(sink->FlushDue(absl::Now()));
  const std::vector<pb::JobEvent> events = Stored();
  ASSERT_EQ(events.size(), 7u);
  for (size_t i = 0; i < events.size(); ++i) EXPECT_EQ(events[i].sequence(), int64_t(i) + 1);
  EXPECT_DOUBLE_EQ(events[6].trial().gain(), 0.5);
  EXPECT_EQ(job.last_sequence(), 7);
  EXPECT_EQ(PublishedUpTo(7), 7);
}

// Trials are stamped from the coarse clock, which lags the precise one by
// up to a tick; a trial after an event stamped later never goes back.
TEST_F(EventSinkTest, EventTimesNeverGoBackwards) {
  pb::Job job = claimed_.job;
  auto sink = Sink(job, claimed_.lease, 3, claimed_.last_sequence);
  const int64_t now = absl::ToUnixMicros(absl::Now());
  pb::JobEvent scored;
  scored.mutable_candidate_scored()->set_policy("policies/1");
  sink->Emit(scored);
  EventBatch::Trial early = TrialWithGain(1, 1.0);
  early.time_micros = now - 8'000;  // Two ticks behind the event above.
  sink->EmitTrial(early);
  EventBatch::Trial later = TrialWithGain(2, 1.0);
  later.time_micros = now + 60'000'000;
  sink->EmitTrial(later);
  EventBatch::Trial early_again = TrialWithGain(3, 1.0);
  early_again.time_micros = now;
  sink->EmitTrial(early_again);
  bool cancel = false;
  ASSERT_TRUE(sink->Flush(&cancel).ok());
  const std::vector<pb::JobEvent> events = Stored();
  ASSERT_EQ(events.size(), 6u);
  const auto micros = [](const pb::JobEvent& e) {
    return e.time().seconds() * 1'000'000 + e.time().nanos() / 1'000;
  };
  EXPECT_GE(micros(events[2]), now);
  EXPECT_EQ(micros(events[3]), micros(events[2]));  // Raised to the event before.
  EXPECT_EQ(micros(events[4]), now + 60'000'000);
  EXPECT_EQ(micros(events[5]), now + 60'000'000);
}

TEST_F(EventSinkTest, AResumedRunDropsTheEventsItsFirstRunStored) {
  pb::Job job = claimed_.job;
  auto first = Sink(job, claimed_.lease, 3, claimed_.last_sequence);
  for (int t = 1; t <= 3; ++t) first->EmitTrial(TrialWithGain(t, 1.0));
  bool cancel = false;
  ASSERT_TRUE(first->Flush(&cancel).ok());  // Events 3..5 are stored.
  // The deterministic run starts over from its first event: 3..5 again,
  // then new ones. Only those reach the store, each number once.
  auto resumed = Sink(job, claimed_.lease, 3, 5);
  for (int t = 1; t <= 3; ++t) {
    EXPECT_FALSE(resumed->caught_up());
    resumed->EmitTrial(TrialWithGain(t, 9.0));
  }
  EXPECT_TRUE(resumed->caught_up());
  resumed->EmitTrial(TrialWithGain(4, 2.0));
  ASSERT_TRUE(resumed->Flush(&cancel).ok());
  const std::vector<pb::JobEvent> events = Stored();
  ASSERT_EQ(events.size(), 6u);
  for (int i = 2; i < 5; ++i) EXPECT_DOUBLE_EQ(events[i].trial().gain(), 1.0) << i;
  EXPECT_EQ(events[5].sequence(), 6);
  EXPECT_DOUBLE_EQ(events[5].trial().gain(), 2.0);
}

TEST_F(EventSinkTest, TheEndComesAfterEveryEventAndIsStoredWithTheJob) {
  pb::Job job = claimed_.job;
  auto sink = Sink(job, claimed_.lease, 3, claimed_.last_sequence);
  sink->EmitTrial(TrialWithGain(1, 0.5));
  sink->EmitFinal(StateEvent(pb::JOB_STATE_SUCCEEDED, ""));
  job.set_state(pb::JOB_STATE_SUCCEEDED);
  ASSERT_TRUE(sink->Finish(nullptr, nullptr).ok());
  const std::vector<pb::JobEvent> events = Stored();
  ASSERT_EQ(events.size(), 4u);
  EXPECT_TRUE(events[2].has_trial());
  EXPECT_EQ(events[3].state_change().state(), pb::JOB_STATE_SUCCEEDED);
  auto stored = store_->GetJob(id_);
  ASSERT_TRUE(stored.ok());
  EXPECT_EQ(stored->state(), pb::JOB_STATE_SUCCEEDED);
  EXPECT_EQ(stored->last_sequence(), 4);
  EXPECT_EQ(PublishedUpTo(4), 4);
}

TEST_F(EventSinkTest, AStaleRunStoresAndPublishesNothing) {
  pb::Job job = claimed_.job;
  auto stale = Sink(job, claimed_.lease, 3, claimed_.last_sequence);
  TakeOverByAnotherRun();
  const size_t before = Stored().size();
  stale->EmitTrial(TrialWithGain(1, 0.5));
  bool cancel = false;
  EXPECT_TRUE(absl::IsAborted(stale->Flush(&cancel)));
  ExpectStaleEndRefused(*stale, job, before);
}

// A job's periodic batches are committed behind it, by the sink's writer
// thread: in order, each number once, published only once stored, and all
// of them before the job's end.
TEST_F(EventSinkTest, BatchesWrittenBehindTheJobAreStoredInOrderBeforeItsEnd) {
  pb::Job job = claimed_.job;
  auto sink = Sink(job, claimed_.lease, 3, claimed_.last_sequence);
  bool cancel = true;
  for (int t = 1; t <= 40; ++t) {
    sink->EmitTrial(TrialWithGain(t, 0.01 * t));
    if (sink->FlushDue(absl::Now())) {
      ASSERT_TRUE(sink->FlushBehind(&cancel).ok()) << t;
    }
  }
  EXPECT_FALSE(cancel);
  sink->EmitTrial(TrialWithGain(41, 0.41));  // Pending at the end.
  sink->EmitFinal(StateEvent(pb::JOB_STATE_SUCCEEDED, ""));
  job.set_state(pb::JOB_STATE_SUCCEEDED);
  ASSERT_TRUE(sink->Finish(nullptr, nullptr).ok());
  const std::vector<pb::JobEvent> events = Stored();
  ASSERT_EQ(events.size(), 44u);
  for (size_t i = 0; i < events.size(); ++i) EXPECT_EQ(events[i].sequence(), int64_t(i) + 1);
  for (int t = 1; t <= 41; ++t) EXPECT_DOUBLE_EQ(events[t + 1].trial().gain(), 0.01 * t) << t;
  EXPECT_EQ(events[43].state_change().state(), pb::JOB_STATE_SUCCEEDED);
  EXPECT_EQ(store_->GetJob(id_)->last_sequence(), 44);
  EXPECT_EQ(PublishedUpTo(44), 44);
}

// A cancel requested while the job runs reaches it through the writes
// behind it, at a later FlushBehind, and is not lost to a write after it.
TEST_F(EventSinkTest, ACancelSeenByAWriteBehindReachesTheJob) {
  pb::Job job = claimed_.job;
  auto sink = Sink(job, claimed_.lease, 3, claimed_.last_sequence);
  ASSERT_TRUE(store_->RequestCancel(id_).ok());
  bool cancel = false;
  const absl::Time deadline = absl::Now() + absl::Seconds(10);
  for (int t = 1; !cancel && absl::Now() < deadline; ++t) {
    sink->EmitTrial(TrialWithGain(t, 1.0));
    if (sink->FlushDue(absl::Now())) {
      ASSERT_TRUE(sink->FlushBehind(&cancel).ok());
    }
    if (!cancel) absl::SleepFor(absl::Milliseconds(1));
  }
  EXPECT_TRUE(cancel);
  ASSERT_TRUE(sink->Flush(&cancel).ok());
  EXPECT_TRUE(cancel);
  sink->EmitTrial(TrialWithGain(1000, 1.0));
  ASSERT_TRUE(sink->FlushBehind(&cancel).ok());
  EXPECT_TRUE(cancel);  // Still: a later write does not take it back.
}

// A write behind that fails stops the writer; the failure reaches the job
// at its next FlushBehind, nothing after it is stored or published, and the
// job's end fails the same way (here: another run took the job over).
TEST_F(EventSinkTest, AWriteBehindThatFailsStopsTheWritesAfterIt) {
  pb::Job job = claimed_.job;
  auto stale = Sink(job, claimed_.lease, 3, claimed_.last_sequence);
  TakeOverByAnotherRun();
  const size_t before = Stored().size();
  bool cancel = false;
  absl::Status s;
  const absl::Time deadline = absl::Now() + absl::Seconds(10);
  for (int t = 1; s.ok() && absl::Now() < deadline; ++t) {
    stale->EmitTrial(TrialWithGain(t, 0.5));
    if (stale->FlushDue(absl::Now())) s = stale->FlushBehind(&cancel);
  }
  EXPECT_TRUE(absl::IsAborted(s)) << s;
  EXPECT_TRUE(absl::IsAborted(stale->FlushBehind(&cancel)));  // It stays.
  ExpectStaleEndRefused(*stale, job, before);
}

}  // namespace
}  // namespace policy_reuse::server
