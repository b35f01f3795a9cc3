// JobStream and StreamRegistry: what a watcher is told to do next (send from
// the window, read the store, wait, stop), wakers called once per change,
// and the shared wire bytes of a batch.
#include "server/job_stream.h"

#include <memory>
#include <vector>

#include "gtest/gtest.h"
#include "server/event_wire.h"

namespace policy_reuse::server {
namespace {

namespace pb = ::policyreuse::v1;

// Events first..last, each a trial.
std::shared_ptr<const EventBatch> Batch(int64_t first, int64_t last) {
  auto batch = std::make_shared<EventBatch>(first);
  for (int64_t s = first; s <= last; ++s) {
    EventBatch::Trial t;
    t.phase = pb::PHASE_SCRATCH;
    t.trial = static_cast<int32_t>(s);
    t.phase_trial = static_cast<int32_t>(s);
    t.total_trials = 1000000;
    t.gain = 0.5;
    t.gain_sum_before = 0.5 * static_cast<double>(s - 1);
    t.time_micros = int64_t{1700000000} * 1000000;
    batch->AppendTrial(t);
  }
  return batch;
}

TEST(JobStreamTest, TellsAWatcherWhereItsNextEventsAre) {
  JobStream stream("jobs/1", /*stored_last=*/2, /*window_events=*/100);
  // Behind what the store holds, nothing published: read the store.
  EXPECT_TRUE(stream.Read(0, 8).read_store);
  // Caught up: nothing to do, not finished.
  JobStream::View idle = stream.Read(2, 8);
  EXPECT_TRUE(idle.chunks.empty());
  EXPECT_FALSE(idle.read_store);
  EXPECT_FALSE(idle.finished);

  stream.Publish(Batch(3, 52));
  stream.Publish(Batch(53, 102));
  JobStream::View live = stream.Read(10, 8);
  ASSERT_EQ(live.chunks.size(), 2u);
  EXPECT_EQ(live.chunks[0]->first_sequence(), 3);
  EXPECT_EQ(live.chunks[1]->last_sequence(), 102);
  EXPECT_EQ(stream.Read(60, 8).chunks.size(), 1u);
  EXPECT_EQ(stream.Read(10, 1).chunks.size(), 1u);
  // Events 1..2 were stored without being published.
  EXPECT_TRUE(stream.Read(1, 8).read_store);

  // The window keeps about 100 events: the oldest batch leaves it, and a
  // watcher that needs it goes to the store.
  stream.Publish(Batch(103, 152));
  EXPECT_TRUE(stream.Read(10, 8).read_store);
  EXPECT_EQ(stream.Read(60, 8).chunks.front()->first_sequence(), 53);
  EXPECT_EQ(stream.last_sequence(), 152);

  // Events stored but not published (a cancel's end) come from the store.
  stream.Finish(153);
  EXPECT_TRUE(stream.Read(152, 8).read_store);
  EXPECT_TRUE(stream.Read(153, 8).finished);
}

TEST(JobStreamTest, WakersAreCalledOnceAtTheNextChange) {
  JobStream stream("jobs/1", 2);
  int woken = 0;
  // Something to read already: no wait.
  EXPECT_EQ(stream.WaitAfter(1, [&] { ++woken; }), 0u);
  const uint64_t token = stream.WaitAfter(2, [&] { ++woken; });
  EXPECT_NE(token, 0u);
  int other = 0;
  const uint64_t cancelled = stream.WaitAfter(2, [&] { ++other; });
  stream.CancelWait(cancelled);
  stream.Advance(3);
  EXPECT_EQ(woken, 1);
  EXPECT_EQ(other, 0);
  stream.Publish(Batch(4, 5));
  EXPECT_EQ(woken, 1);  // Once only.
  ASSERT_NE(stream.WaitAfter(5, [&] { ++woken; }), 0u);
  stream.WakeAll();
  EXPECT_EQ(woken, 2);
  ASSERT_NE(stream.WaitAfter(5, [&] { ++woken; }), 0u);
  stream.Finish(5);
  EXPECT_EQ(woken, 3);
  // Finished: nothing to wait for.
  EXPECT_EQ(stream.WaitAfter(5, [&] { ++woken; }), 0u);
}

TEST(StreamRegistryTest, OneStreamPerJobUntilItsEnd) {
  StreamRegistry registry;
  auto a = registry.Open(7, "jobs/7", 1);
  auto b = registry.Open(7, "jobs/7", 99);
  EXPECT_EQ(a, b);
  EXPECT_EQ(a->last_sequence(), 1);  // Created once, with the first caller's figure.
  auto other = std::make_shared<JobStream>("jobs/7", 1);
  registry.Remove(7, other.get());  // Not its stream: kept.
  EXPECT_EQ(registry.Find(7), a);
  int woken = 0;
  ASSERT_NE(a->WaitAfter(1, [&] { ++woken; }), 0u);
  registry.Finish(7, 2);  // A queued job cancelled.
  EXPECT_EQ(woken, 1);
  EXPECT_EQ(registry.Find(7), nullptr);
  EXPECT_TRUE(a->Read(2, 8).finished);
  EXPECT_TRUE(a->Read(1, 8).read_store);
}

TEST(WireChunkTest, EveryEventAndEveryRunIsAValidMessage) {
  auto batch = Batch(10, 40);
  WireChunk chunk("jobs/3", batch);
  std::vector<pb::JobEvent> expected;
  batch->ExpandAfter("jobs/3", 0, &expected);
  for (int64_t s = 10; s <= 40; ++s) {
    std::vector<grpc::Slice> slices;
    ASSERT_TRUE(chunk.Event(s).Dump(&slices).ok());
    std::string bytes;
    for (const auto& slice : slices)
      bytes.append(reinterpret_cast<const char*>(slice.begin()), slice.size());
    pb::JobEvent e;
    ASSERT_TRUE(e.ParseFromString(bytes));
    EXPECT_EQ(e.SerializeAsString(), expected[s - 10].SerializeAsString());
  }
  std::vector<grpc::Slice> slices;
  ASSERT_TRUE(chunk.Events(15, 33).Dump(&slices).ok());
  std::string bytes;
  for (const auto& slice : slices)
    bytes.append(reinterpret_cast<const char*>(slice.begin()), slice.size());
  EXPECT_EQ(bytes.size(), chunk.EventsBytes(15, 33));
  pb::WatchJobBatchesResponse response;
  ASSERT_TRUE(response.ParseFromString(bytes));
  ASSERT_EQ(response.events_size(), 19);
  for (int i = 0; i < 19; ++i) {
    EXPECT_EQ(response.events(i).SerializeAsString(), expected[5 + i].SerializeAsString());
  }
}

}  // namespace
}  // namespace policy_reuse::server
