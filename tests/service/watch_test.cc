// WatchJob: stored events replayed, live events followed, resumption with no
// gap and no duplicate, several watchers at once.
#include <thread>

#include "gtest/gtest.h"
#include "tests/service/test_util.h"

namespace policy_reuse::testing {
namespace {

class WatchTest : public ServiceTest {};

TEST_F(WatchTest, ResumesMidStreamWithNoGapOrDuplicate) {
  ImportOfficeLibrary(*stub_);
  pb::JobSpec spec = OfficeSpec(12, 15);
  spec.mutable_total_trials()->set_value(20000);
  spec.set_skip_library(true);
  const pb::Job job = Submit(*stub_, spec);

  // A client reads 300 events, drops the connection, and reconnects.
  const WatchResult first = Watch(*stub_, job.name(), 0, 300);
  ASSERT_EQ(first.events.size(), 300u);
  EXPECT_EQ(first.status.error_code(), grpc::StatusCode::CANCELLED);
  ExpectGapless(first.events);
  const int64_t last_seen = first.events.back().sequence();
  const WatchResult rest = Watch(*stub_, job.name(), last_seen);
  ASSERT_TRUE(rest.status.ok()) << rest.status.error_message();
  ExpectGapless(rest.events, last_seen);
  EXPECT_EQ(CountTrialEvents(first.events) + CountTrialEvents(rest.events), 20000);
  EXPECT_EQ(rest.events.back().state_change().state(), pb::JOB_STATE_SUCCEEDED);

  // After the end, a watch replays from the store: the same events.
  const WatchResult replay = Watch(*stub_, job.name(), 0);
  ASSERT_TRUE(replay.status.ok());
  ASSERT_EQ(replay.events.size(), first.events.size() + rest.events.size());
  for (size_t i = 0; i < first.events.size(); ++i) {
    EXPECT_EQ(replay.events[i].SerializeAsString(), first.events[i].SerializeAsString());
  }
  const WatchResult tail = Watch(*stub_, job.name(), replay.events.size() - 5);
  ASSERT_TRUE(tail.status.ok());
  ExpectGapless(tail.events, replay.events.size() - 5);
  EXPECT_EQ(tail.events.size(), 5u);
  // Past the last event: nothing, and the stream ends at once.
  const WatchResult beyond = Watch(*stub_, job.name(), replay.events.size() + 100);
  EXPECT_TRUE(beyond.status.ok());
  EXPECT_TRUE(beyond.events.empty());
}

TEST_F(WatchTest, TwoConcurrentWatchersSeeTheSameEvents) {
  pb::JobSpec spec = OfficeSpec(12, 15);
  spec.mutable_total_trials()->set_value(10000);
  const pb::Job job = Submit(*stub_, spec);
  WatchResult a, b;
  std::thread ta([&] { a = Watch(*server_.NewStub(), job.name()); });
  std::thread tb([&] { b = Watch(*server_.NewStub(), job.name()); });
  ta.join();
  tb.join();
  ASSERT_TRUE(a.status.ok());
  ASSERT_TRUE(b.status.ok());
  ExpectGapless(a.events);
  ASSERT_EQ(a.events.size(), b.events.size());
  for (size_t i = 0; i < a.events.size(); ++i) {
    ASSERT_EQ(a.events[i].SerializeAsString(), b.events[i].SerializeAsString());
  }
  EXPECT_EQ(CountTrialEvents(a.events), 10000);
}

TEST_F(WatchTest, SlowWatcherDoesNotHoldTheJobBack) {
  pb::JobSpec spec = OfficeSpec(12, 15);
  spec.mutable_total_trials()->set_value(10000);
  const pb::Job job = Submit(*stub_, spec);
  // Read a few events, then stall while the job runs to the end.
  pb::WatchJobRequest request;
  request.set_name(job.name());
  grpc::ClientContext context;
  auto reader = stub_->WatchJob(&context, request);
  pb::JobEvent event;
  ASSERT_TRUE(reader->Read(&event));
  WaitForState(*stub_, job.name(), pb::JOB_STATE_SUCCEEDED);
  // The stalled watcher still gets every event, in order, from the store.
  std::vector<pb::JobEvent> events = {event};
  while (reader->Read(&event)) events.push_back(event);
  ASSERT_TRUE(reader->Finish().ok());
  ExpectGapless(events);
  EXPECT_EQ(CountTrialEvents(events), 10000);
}

TEST_F(WatchTest, UnknownJobIsNotFound) {
  const WatchResult w = Watch(*stub_, "jobs/999");
  EXPECT_EQ(w.status.error_code(), grpc::StatusCode::NOT_FOUND);
  const WatchResult bad = Watch(*stub_, "job/1");
  EXPECT_EQ(bad.status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(bad.status.error_message().find("name"), std::string::npos);
}

}  // namespace
}  // namespace policy_reuse::testing
