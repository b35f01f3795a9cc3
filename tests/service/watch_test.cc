// WatchJob: stored events replayed, live events followed, resumption with no
// gap and no duplicate, several watchers at once.
#include <fstream>
#include <string>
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

TEST_F(WatchTest, BatchesCarryTheSameEventsAsOneEventPerMessage) {
  pb::JobSpec spec = OfficeSpec(12, 15);
  spec.mutable_total_trials()->set_value(30000);
  spec.set_skip_library(true);
  const pb::Job job = Submit(*stub_, spec);
  size_t messages = 0;
  const WatchResult live = WatchBatches(*stub_, job.name(), 0, &messages);
  ASSERT_TRUE(live.status.ok()) << live.status.error_message();
  ExpectGapless(live.events);
  EXPECT_EQ(CountTrialEvents(live.events), 30000);
  EXPECT_LT(messages * 20, live.events.size()) << messages << " messages";
  const WatchResult one_each = Watch(*stub_, job.name(), 0);
  ASSERT_TRUE(one_each.status.ok());
  ASSERT_EQ(one_each.events.size(), live.events.size());
  for (size_t i = 0; i < live.events.size(); ++i) {
    ASSERT_EQ(one_each.events[i].SerializeAsString(), live.events[i].SerializeAsString()) << i;
  }
  // Resumption inside a stored batch.
  const WatchResult tail = WatchBatches(*stub_, job.name(), 12345);
  ASSERT_TRUE(tail.status.ok());
  ExpectGapless(tail.events, 12345);
  EXPECT_EQ(tail.events.size(), live.events.size() - 12345);
}

#if defined(__SANITIZE_ADDRESS__)
constexpr bool kAddressSanitizer = true;
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
constexpr bool kAddressSanitizer = true;
#else
constexpr bool kAddressSanitizer = false;
#endif
#else
constexpr bool kAddressSanitizer = false;
#endif

int64_t RssBytes(pid_t pid) {
  std::ifstream status("/proc/" + std::to_string(pid) + "/status");
  std::string key;
  while (status >> key) {
    if (key == "VmRSS:") {
      int64_t kb = 0;
      status >> kb;
      return kb * 1024;
    }
  }
  return 0;
}

// Watchers that stop reading (one of each form) while a job emits 500,000
// events (about 30 MB on the wire, far beyond what gRPC's flow control lets
// through): the job runs to its end all the same, the server does not hold
// the events for them, and they get every event once they read again.
TEST_F(WatchTest, StalledWatchersDoNotHoldTheJobOrItsEvents) {
  pb::JobSpec spec = OfficeSpec(12, 15);
  spec.mutable_total_trials()->set_value(500000);
  spec.set_skip_library(true);
  const int64_t rss_before = RssBytes(server_.pid());
  const pb::Job job = Submit(*stub_, spec);
  grpc::ClientContext one_context;
  pb::WatchJobRequest one_request;
  one_request.set_name(job.name());
  auto one = stub_->WatchJob(&one_context, one_request);
  grpc::ClientContext batches_context;
  pb::WatchJobBatchesRequest batches_request;
  batches_request.set_name(job.name());
  auto batches = stub_->WatchJobBatches(&batches_context, batches_request);
  pb::JobEvent event;
  ASSERT_TRUE(one->Read(&event));
  pb::WatchJobBatchesResponse response;
  ASSERT_TRUE(batches->Read(&response));
  // Neither reads while the job runs.
  WaitForState(*stub_, job.name(), pb::JOB_STATE_SUCCEEDED);
  const int64_t rss_grew = RssBytes(server_.pid()) - rss_before;
  // Under AddressSanitizer (which builds the server too) freed memory stays
  // resident in its quarantine, so the server's size says nothing there.
  if (!kAddressSanitizer) {
    EXPECT_LT(rss_grew, int64_t{24} << 20) << "the server grew by " << (rss_grew >> 20) << " MiB";
  }

  std::vector<pb::JobEvent> all = {event};
  while (one->Read(&event)) all.push_back(event);
  ASSERT_TRUE(one->Finish().ok());
  ExpectGapless(all);
  EXPECT_EQ(CountTrialEvents(all), 500000);
  std::vector<pb::JobEvent> from_batches(response.events().begin(), response.events().end());
  while (batches->Read(&response)) {
    for (auto& e : *response.mutable_events()) from_batches.push_back(std::move(e));
  }
  ASSERT_TRUE(batches->Finish().ok());
  ASSERT_EQ(from_batches.size(), all.size());
  EXPECT_EQ(from_batches.back().SerializeAsString(), all.back().SerializeAsString());
}

TEST_F(WatchTest, UnknownJobIsNotFound) {
  const WatchResult w = Watch(*stub_, "jobs/999");
  EXPECT_EQ(w.status.error_code(), grpc::StatusCode::NOT_FOUND);
  const WatchResult bad = Watch(*stub_, "job/1");
  EXPECT_EQ(bad.status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(bad.status.error_message().find("name"), std::string::npos);
  EXPECT_EQ(WatchBatches(*stub_, "jobs/999", 0).status.error_code(), grpc::StatusCode::NOT_FOUND);
  const WatchResult negative = WatchBatches(*stub_, "jobs/1", -1);
  EXPECT_EQ(negative.status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(negative.status.error_message().find("after_sequence"), std::string::npos);
}

}  // namespace
}  // namespace policy_reuse::testing
