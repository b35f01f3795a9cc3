// A bounded kill -9 soak: jobs running, queued, cancelled and watched while
// the server is killed again and again. Afterwards every acknowledged job
// has ended, with a gapless stream whose terminal event is its last; what
// watchers saw before a crash is exactly the stored prefix; succeeded jobs
// have their policy (checksum intact), cancelled ones none; a resumed job
// learned what an uninterrupted run learns; SQLite's integrity check passes.
//
// PR_SOAK_CYCLES sets the number of crashes (default 3; CI runs the
// default, a person may run hundreds).
#include <sqlite3.h>

#include <chrono>
#include <cstdlib>
#include <map>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "common/policy_codec.h"
#include "gtest/gtest.h"
#include "tests/service/test_util.h"

namespace policy_reuse::testing {
namespace {

int SoakCycles() {
  const char* env = std::getenv("PR_SOAK_CYCLES");
  return env != nullptr && std::atoi(env) > 0 ? std::atoi(env) : 3;
}

std::string IntegrityCheck(const std::string& db_path) {
  sqlite3* db = nullptr;
  if (sqlite3_open(db_path.c_str(), &db) != SQLITE_OK) return "cannot open";
  std::string result;
  sqlite3_exec(
      db, "PRAGMA integrity_check",
      [](void* out, int, char** values, char**) {
        *static_cast<std::string*>(out) += values[0] ? values[0] : "";
        return 0;
      },
      &result, nullptr);
  sqlite3_close(db);
  return result;
}

bool IsEnd(pb::JobState s) {
  return s == pb::JOB_STATE_SUCCEEDED || s == pb::JOB_STATE_FAILED || s == pb::JOB_STATE_CANCELLED;
}

struct Acknowledged {
  pb::Job job;
  bool cancel_accepted = false;
};

TEST(SoakTest, KilledAgainAndAgainLosesNothing) {
  TempDir dir;
  const std::string db = dir.path() + "/soak.db";
  ServerProcess server(db, {"--workers=2", "--checkpoint_trials=3000"});
  server.Start();
  auto stub = server.NewStub();
  ImportOfficeLibrary(*stub);

  std::mt19937 rng(20261214);  // The soak itself is reproducible too.
  std::vector<Acknowledged> jobs;
  std::vector<std::vector<pb::JobEvent>> seen_before_crash;
  std::vector<std::string> watched;
  const int cycles = SoakCycles();
  for (int cycle = 0; cycle < cycles; ++cycle) {
    // New work: short and long, reuse and from scratch.
    for (int i = 0; i < 3; ++i) {
      static constexpr int kGoals[][2] = {{12, 15}, {10, 17}, {3, 3}, {5, 5}};
      const auto& goal = kGoals[rng() % 4];
      pb::JobSpec spec = OfficeSpec(goal[0], goal[1], 1000 + jobs.size());
      spec.mutable_total_trials()->set_value(i == 0 ? 20000 : 4000);
      if (i == 0) {
        // Slow by construction (gamma 0: most trials run all H = 1000
        // steps, seconds of work), so it is running when the crash comes
        // whatever the machine's speed.
        spec.mutable_horizon()->set_value(1000);
        spec.mutable_gamma()->set_value(0);
      }
      if (i == 2) spec.set_from_scratch(true);
      if (i == 1) spec.set_skip_library(true);
      pb::SubmitTaskRequest request;
      *request.mutable_spec() = spec;
      request.set_request_id("soak-" + std::to_string(jobs.size()));
      grpc::ClientContext context;
      pb::Job job;
      const grpc::Status s = stub->SubmitTask(&context, request, &job);
      ASSERT_TRUE(s.ok()) << s.error_message();
      jobs.push_back({job});
    }
    // Cancel one of the active jobs.
    {
      Acknowledged& victim = jobs[rng() % jobs.size()];
      grpc::ClientContext context;
      pb::CancelJobRequest request;
      request.set_name(victim.job.name());
      pb::Job response;
      if (stub->CancelJob(&context, request, &response).ok()) victim.cancel_accepted = true;
    }
    // Watch the newest long job until the crash cuts the stream.
    const std::string target = jobs[jobs.size() - 3].job.name();
    std::vector<pb::JobEvent> events;
    std::thread watcher([&, target] {
      auto watch_stub = server.NewStub();
      grpc::ClientContext context;
      pb::WatchJobRequest request;
      request.set_name(target);
      auto reader = watch_stub->WatchJob(&context, request);
      pb::JobEvent e;
      while (reader->Read(&e)) events.push_back(e);
      reader->Finish();
    });
    std::this_thread::sleep_for(std::chrono::milliseconds(150 + rng() % 400));
    server.Kill();
    watcher.join();
    watched.push_back(target);
    seen_before_crash.push_back(std::move(events));
    server.Start();
    stub = server.NewStub();
  }

  // Let everything end.
  for (Acknowledged& a : jobs) {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(120);
    pb::Job job;
    do {
      grpc::ClientContext context;
      pb::GetJobRequest request;
      request.set_name(a.job.name());
      ASSERT_TRUE(stub->GetJob(&context, request, &job).ok()) << a.job.name() << " was lost";
      if (IsEnd(job.state())) break;
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    } while (std::chrono::steady_clock::now() < deadline);
    ASSERT_TRUE(IsEnd(job.state())) << job.DebugString();
    a.job = job;
  }

  std::map<std::string, std::vector<pb::JobEvent>> streams;
  for (const Acknowledged& a : jobs) {
    SCOPED_TRACE(a.job.name());
    const WatchResult all = Watch(*stub, a.job.name());
    ASSERT_TRUE(all.status.ok()) << all.status.error_message();
    ExpectGapless(all.events);
    ASSERT_FALSE(all.events.empty());
    EXPECT_EQ(all.events.back().state_change().state(), a.job.state());
    EXPECT_EQ(all.events.back().sequence(), a.job.last_sequence());
    int terminal = 0;
    for (const auto& e : all.events)
      terminal += e.has_state_change() && IsEnd(e.state_change().state());
    EXPECT_EQ(terminal, 1);
    if (a.cancel_accepted) {
      EXPECT_EQ(a.job.state(), pb::JOB_STATE_CANCELLED);
    }
    if (a.job.state() == pb::JOB_STATE_FAILED)
      ADD_FAILURE() << a.job.error().code() << " " << a.job.error().message();
    if (a.job.spec().skip_library()) {
      EXPECT_TRUE(a.job.result().learned_policy().empty());
      streams[a.job.name()] = all.events;
      continue;
    }
    const std::string policy = "policies/" + a.job.spec().policy_id();
    grpc::ClientContext context;
    pb::ExportPolicyRequest request;
    request.set_name(policy);
    auto reader = stub->ExportPolicy(&context, request);
    pb::ExportPolicyResponse chunk;
    std::string data;
    uint32_t checksum = 0;
    while (reader->Read(&chunk)) {
      if (chunk.has_policy()) checksum = chunk.policy().checksum();
      data += chunk.data();
    }
    const grpc::Status exported = reader->Finish();
    if (a.job.state() == pb::JOB_STATE_SUCCEEDED) {
      EXPECT_EQ(CountTrialEvents(all.events), a.job.spec().total_trials().value());
      ASSERT_TRUE(exported.ok()) << exported.error_message();
      EXPECT_EQ(checksum, Crc32(data.substr(0, data.size() - 4)));
      EXPECT_TRUE(DecodeQTableBinary(data).ok());
    } else {
      EXPECT_EQ(exported.error_code(), grpc::StatusCode::NOT_FOUND) << policy;
    }
    streams[a.job.name()] = all.events;
  }
  // What a watcher saw before each crash is exactly the stored prefix.
  for (size_t i = 0; i < watched.size(); ++i) {
    const auto& stored = streams[watched[i]];
    ASSERT_LE(seen_before_crash[i].size(), stored.size());
    for (size_t k = 0; k < seen_before_crash[i].size(); ++k) {
      ASSERT_EQ(seen_before_crash[i][k].SerializeAsString(), stored[k].SerializeAsString())
          << watched[i] << " event " << k;
    }
  }
  int resumed = 0;
  for (const Acknowledged& a : jobs) resumed += a.job.restarts() > 0;
  EXPECT_GT(resumed, 0) << "no job was running at a crash; the soak tested nothing";
  // A long job that lived through a crash learned what an uninterrupted run
  // of its spec learns.
  for (const Acknowledged& a : jobs) {
    if (a.job.state() != pb::JOB_STATE_SUCCEEDED || a.job.restarts() == 0 ||
        a.job.spec().skip_library()) {
      continue;
    }
    pb::JobSpec again = a.job.spec();
    again.set_policy_id("rerun");
    const pb::Job rerun = WaitForState(*stub, Submit(*stub, again).name(), pb::JOB_STATE_SUCCEEDED);
    EXPECT_EQ(rerun.result().test_gain(), a.job.result().test_gain()) << a.job.name();
    EXPECT_EQ(rerun.result().average_gain(), a.job.result().average_gain()) << a.job.name();
    break;
  }
  ASSERT_EQ(server.Stop(), 0);
  EXPECT_EQ(IntegrityCheck(db), "ok");
}

}  // namespace
}  // namespace policy_reuse::testing
