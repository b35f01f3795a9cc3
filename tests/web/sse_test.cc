// Server-Sent Events of a job's events from a real prserver: every event
// once and in order, resumed after a dropped connection by Last-Event-ID or
// ?after=, ending with the job; the bound on open streams.
#include <atomic>
#include <thread>

#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/time/clock.h"
#include "gtest/gtest.h"
#include "nlohmann/json.hpp"
#include "tests/web/http_client.h"

namespace policy_reuse::testing {
namespace {

using nlohmann::json;

std::string Submit(httplib::Client& client, int trials) {
  auto r = client.Post(
      "/api/jobs",
      absl::StrCat(
          R"({"spec":{"domain":"domains/office","task":{"goals":[{"x":12,"y":15}]},"totalTrials":)",
          trials, R"(,"seed":3}})"),
      "application/json");
  EXPECT_TRUE(r);
  if (!r) return "";
  EXPECT_EQ(r->status, 201) << r->body;
  return json::parse(r->body)["name"];
}

struct Read {
  std::vector<SseMessage> messages;
  bool complete = false;  // The stream ended by itself (not dropped by us).
  int status = 0;
};

// Reads /api/jobs/1/events with `headers` until `stop` says so (then drops
// the connection) or the stream ends.
Read ReadEvents(httplib::Client& client, const std::string& path, const httplib::Headers& headers,
                const std::function<bool(const SseMessage&)>& stop) {
  Read read;
  SseParser parser;
  bool dropped = false;
  auto r = client.Get(path, headers, [&](const char* data, size_t size) {
    for (SseMessage& m : parser.Feed(data, size)) {
      read.messages.push_back(m);
      if (stop(m)) {
        dropped = true;
        return false;
      }
    }
    return true;
  });
  read.complete = !dropped && r;
  if (r) read.status = r->status;
  return read;
}

class SseTest : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_TRUE(server_.Start().ok());
    client_ = server_.Client();
  }
  HttpPrserver server_{{"--http_max_sse_connections=2", "--checkpoint_trials=500"}};
  std::unique_ptr<httplib::Client> client_;
};

TEST_F(SseTest, ResumesAfterADroppedConnectionWithLastEventId) {
  const std::string job = Submit(*client_, 20000);
  ASSERT_EQ(job, "jobs/1");
  Read first = ReadEvents(*client_, "/api/jobs/1/events", {},
                          [](const SseMessage& m) { return m.id >= 150; });
  ASSERT_FALSE(first.complete);
  ASSERT_FALSE(first.messages.empty());
  const int64_t last_seen = first.messages.back().id;
  EXPECT_EQ(last_seen, 150);
  Read rest =
      ReadEvents(*client_, "/api/jobs/1/events", {{"Last-Event-ID", std::to_string(last_seen)}},
                 [](const SseMessage&) { return false; });
  ASSERT_TRUE(rest.complete);
  EXPECT_EQ(rest.status, 200);
  // Every event once, in order, then "end".
  std::vector<SseMessage> all = first.messages;
  all.insert(all.end(), rest.messages.begin(), rest.messages.end());
  ASSERT_GE(all.size(), 20003u);
  ASSERT_EQ(all.back().event, "end");
  all.pop_back();
  for (size_t i = 0; i < all.size(); ++i) {
    ASSERT_EQ(all[i].id, static_cast<int64_t>(i + 1)) << all[i].data;
    const json e = json::parse(all[i].data);
    ASSERT_EQ(e["sequence"], std::to_string(i + 1));
    ASSERT_EQ(e["job"], "jobs/1");
  }
  const json last = json::parse(all.back().data);
  EXPECT_EQ(last["stateChange"]["state"], "JOB_STATE_SUCCEEDED") << all.back().data;
  int trials = 0;
  for (const auto& m : all) trials += absl::StrContains(m.data, "\"trial\":{") ? 1 : 0;
  EXPECT_EQ(trials, 20000);
  const json job_json = json::parse(client_->Get("/api/jobs/1")->body);
  EXPECT_EQ(job_json["lastSequence"], std::to_string(all.size()));
}

TEST_F(SseTest, AfterQueryResumesToo) {
  Submit(*client_, 300);
  Read read = ReadEvents(*client_, "/api/jobs/1/events?after=250", {},
                         [](const SseMessage&) { return false; });
  ASSERT_TRUE(read.complete);
  ASSERT_GE(read.messages.size(), 2u);
  EXPECT_EQ(read.messages.front().id, 251);
  EXPECT_EQ(read.messages.back().event, "end");
  // Resuming after the last event: only the end.
  const int64_t last = read.messages[read.messages.size() - 2].id;
  Read none = ReadEvents(*client_, absl::StrCat("/api/jobs/1/events?after=", last), {},
                         [](const SseMessage&) { return false; });
  ASSERT_EQ(none.messages.size(), 1u);
  EXPECT_EQ(none.messages[0].event, "end");
}

TEST_F(SseTest, FollowsALiveJobToItsEndAndBoundsOpenStreams) {
  Submit(*client_, 1000000);
  std::atomic<int> open{0};
  std::vector<Read> reads(2);
  std::vector<std::thread> readers;
  readers.reserve(2);
  for (int i = 0; i < 2; ++i) {
    readers.emplace_back([&, i] {
      auto client = server_.Client();
      client->set_read_timeout(60);
      bool counted = false;
      reads[i] = ReadEvents(*client, "/api/jobs/1/events", {}, [&](const SseMessage&) {
        if (!counted) open.fetch_add(1);
        counted = true;
        return false;
      });
    });
  }
  const absl::Time deadline = absl::Now() + absl::Seconds(20);
  while (open.load() < 2 && absl::Now() < deadline) absl::SleepFor(absl::Milliseconds(10));
  ASSERT_EQ(open.load(), 2);
  // A third is refused while two are open.
  auto refused = client_->Get("/api/jobs/1/events");
  ASSERT_TRUE(refused);
  EXPECT_EQ(refused->status, 503);
  EXPECT_TRUE(absl::StrContains(refused->body, "--http_max_sse_connections")) << refused->body;
  ASSERT_EQ(client_->Post("/api/jobs/1/cancel", "", "application/json")->status, 200);
  for (auto& t : readers) t.join();
  for (const Read& r : reads) {
    ASSERT_TRUE(r.complete);
    ASSERT_GE(r.messages.size(), 2u);
    EXPECT_EQ(r.messages.back().event, "end");
    const json last = json::parse(r.messages[r.messages.size() - 2].data);
    EXPECT_EQ(last["stateChange"]["state"], "JOB_STATE_CANCELLED");
  }
  // The slots are free again.
  Read again = ReadEvents(*client_, "/api/jobs/1/events?after=1", {},
                          [](const SseMessage&) { return false; });
  EXPECT_TRUE(again.complete);
  EXPECT_EQ(again.status, 200);
}

TEST(SseShutdownTest, ShutdownEndsAnIdleStream) {
  HttpPrserver server({"--workers=1"});
  ASSERT_TRUE(server.Start().ok());
  auto client = server.Client();
  Submit(*client, 1000000);
  Submit(*client, 1000000);  // Queued behind the first: its stream stays idle.
  std::atomic<bool> open{false};
  Read read;
  std::thread reader([&] {
    auto c = server.Client();
    c->set_read_timeout(30);
    read = ReadEvents(*c, "/api/jobs/2/events", {}, [&](const SseMessage& /*m*/) {
      open = true;  // Its first event, QUEUED.
      return false;
    });
  });
  const absl::Time deadline = absl::Now() + absl::Seconds(10);
  while (!open.load() && absl::Now() < deadline) absl::SleepFor(absl::Milliseconds(10));
  ASSERT_TRUE(open.load());
  const absl::Time stop_start = absl::Now();
  EXPECT_NE(server.process().Stop(absl::Seconds(20)), -1);
  reader.join();
  EXPECT_LT(absl::Now() - stop_start, absl::Seconds(10));
  ASSERT_EQ(read.messages.size(), 2u);
  EXPECT_EQ(read.messages[0].id, 1);
  EXPECT_EQ(read.messages.back().event, "shutdown");
  EXPECT_EQ(read.messages.back().data, R"({"after":1})");
}

}  // namespace
}  // namespace policy_reuse::testing
