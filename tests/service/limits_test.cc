// Every response fits the message limit, and no request can make the
// server spend unbounded CPU, memory or threads: list pages bounded by
// bytes, export chunks that follow --max_message_bytes, the goal cap and
// linear goal validation, watcher caps, idle watchers that cost no CPU, and
// the job memory estimate.
#include <dirent.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

#include "gtest/gtest.h"
#include "tests/service/test_util.h"

namespace policy_reuse::testing {
namespace {

// A task with the first n inner cells of an open map of width w as goals.
pb::Task ManyGoals(int n, int w) {
  pb::Task task;
  for (int i = 0; i < n; ++i) {
    pb::Cell* c = task.add_goals();
    c->set_x(1 + i % (w - 2));
    c->set_y(1 + i / (w - 2));
  }
  return task;
}

// User + system CPU seconds of every thread of `pid` but the busiest one
// (a job's worker, when one runs), from /proc.
int ThreadCount(pid_t pid) {
  int n = 0;
  for ([[maybe_unused]] const auto& entry :
       std::filesystem::directory_iterator("/proc/" + std::to_string(pid) + "/task")) {
    ++n;
  }
  return n;
}

double CpuSecondsOfIdleThreads(pid_t pid) {
  const std::string dir = "/proc/" + std::to_string(pid) + "/task";
  double total = 0, busiest = 0;
  DIR* d = opendir(dir.c_str());
  if (d == nullptr) return -1;
  while (dirent* e = readdir(d)) {
    if (e->d_name[0] == '.') continue;
    std::ifstream in(dir + "/" + e->d_name + "/stat");
    std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    const size_t close = text.rfind(')');
    if (close == std::string::npos) continue;
    std::istringstream fields(text.substr(close + 2));
    std::string field;
    double utime = 0, stime = 0;
    for (int i = 3; i <= 15 && (fields >> field); ++i) {
      if (i == 14) utime = std::stod(field);
      if (i == 15) stime = std::stod(field);
    }
    const double seconds = (utime + stime) / static_cast<double>(sysconf(_SC_CLK_TCK));
    total += seconds;
    busiest = std::max(busiest, seconds);
  }
  closedir(d);
  return total - busiest;
}

class LimitsTest : public ServiceTest {};

// Five maximal domains are 5 MiB: more than a client with gRPC's default
// 4 MiB receive limit (grpcurl's) can take in one message.
TEST_F(LimitsTest, DomainPagesFitAFourMiBClient) {
  const std::string big = OpenMap(1024, 1024);
  for (int i = 0; i < 5; ++i) {
    ASSERT_TRUE(CreateDomain(*stub_, "big" + std::to_string(i), big).ok());
  }
  grpc::ChannelArguments args;
  args.SetMaxReceiveMessageSize(4 << 20);
  auto channel =
      grpc::CreateCustomChannel(server_.address(), grpc::InsecureChannelCredentials(), args);
  auto stub = pb::PolicyReuse::NewStub(channel);
  std::vector<std::string> names;
  std::string token;
  int pages = 0;
  do {
    pb::ListDomainsRequest request;
    request.set_page_token(token);
    grpc::ClientContext context;
    pb::ListDomainsResponse response;
    const grpc::Status s = stub->ListDomains(&context, request, &response);
    ASSERT_TRUE(s.ok()) << s.error_message();
    ASSERT_GT(response.domains_size(), 0);
    for (const auto& d : response.domains()) names.push_back(d.name());
    token = response.next_page_token();
    ASSERT_LT(++pages, 10);
  } while (!token.empty());
  EXPECT_EQ(names.size(), 6u);  // office and big0..big4, each once.
  EXPECT_GT(pages, 1);
}

class SmallMessageTest : public ServiceTest {
 protected:
  SmallMessageTest() : ServiceTest({"--max_message_bytes=65536", "--workers=1"}) {}
};

TEST_F(SmallMessageTest, JobPagesWithLargeGoalListsFitTheLimit) {
  ASSERT_TRUE(CreateDomain(*stub_, "open", OpenMap(64, 64)).ok());
  for (int i = 0; i < 8; ++i) {
    pb::JobSpec spec;
    spec.set_domain("domains/open");
    *spec.mutable_task() = ManyGoals(2000, 64);  // About 12 KB per job.
    spec.set_from_scratch(true);
    spec.mutable_total_trials()->set_value(1);
    spec.set_skip_library(true);
    Submit(*stub_, spec);
  }
  int jobs = 0;
  std::string token;
  do {
    pb::ListJobsRequest request;
    request.set_page_token(token);
    grpc::ClientContext context;
    pb::ListJobsResponse response;
    const grpc::Status s = stub_->ListJobs(&context, request, &response);
    ASSERT_TRUE(s.ok()) << s.error_message();
    ASSERT_GT(response.jobs_size(), 0);
    jobs += response.jobs_size();
    token = response.next_page_token();
  } while (!token.empty());
  EXPECT_EQ(jobs, 8);
}

class TinyMessageTest : public ServiceTest {
 protected:
  TinyMessageTest() : ServiceTest({"--max_message_bytes=8192"}) {}
};

TEST_F(TinyMessageTest, ExportChunksFollowTheMessageLimit) {
  ASSERT_TRUE(CreateDomain(*stub_, "room", OpenMap(40, 40)).ok());  // 1600 states.
  pb::JobSpec spec;
  spec.set_domain("domains/room");
  *spec.mutable_task() = TaskAt(5, 5);
  spec.set_from_scratch(true);
  spec.mutable_total_trials()->set_value(3);
  spec.set_policy_id("room-policy");
  const pb::Job job = Submit(*stub_, spec);
  WaitForState(*stub_, job.name(), pb::JOB_STATE_SUCCEEDED);
  for (const pb::ExportFormat format : {pb::EXPORT_FORMAT_BINARY, pb::EXPORT_FORMAT_JSON}) {
    pb::ExportPolicyRequest request;
    request.set_name("policies/room-policy");
    request.set_format(format);
    grpc::ClientContext context;
    auto reader = stub_->ExportPolicy(&context, request);
    pb::ExportPolicyResponse chunk;
    size_t bytes = 0;
    int chunks = 0;
    while (reader->Read(&chunk)) {
      bytes += chunk.data().size();
      ++chunks;
      EXPECT_LE(chunk.ByteSizeLong(), 8192u);
    }
    const grpc::Status s = reader->Finish();
    ASSERT_TRUE(s.ok()) << s.error_message();
    // The table (about 30 KB in binary, more in JSON) needed several chunks.
    EXPECT_GT(bytes, 3u * 8192);
    EXPECT_GE(chunks, 4);
  }
  // The FULL view cannot fit: a clear error pointing to ExportPolicy.
  pb::GetPolicyRequest get;
  get.set_name("policies/room-policy");
  get.set_view(pb::POLICY_VIEW_FULL);
  grpc::ClientContext context;
  pb::Policy policy;
  const grpc::Status s = stub_->GetPolicy(&context, get, &policy);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::FAILED_PRECONDITION) << s.error_message();
  EXPECT_NE(s.error_message().find("ExportPolicy"), std::string::npos) << s.error_message();
  // And list pages stay under the limit too.
  for (int i = 0; i < 4; ++i) {
    ASSERT_TRUE(CreateDomain(*stub_, "room" + std::to_string(i), OpenMap(40, 40)).ok());
  }
  pb::ListDomainsRequest list;
  grpc::ClientContext list_context;
  pb::ListDomainsResponse page;
  const grpc::Status listed = stub_->ListDomains(&list_context, list, &page);
  ASSERT_TRUE(listed.ok()) << listed.error_message();
  EXPECT_FALSE(page.next_page_token().empty());
}

class GoalCapTest : public ServiceTest {
 protected:
  GoalCapTest() : ServiceTest({"--max_goals=100"}) {}
};

TEST_F(GoalCapTest, TooManyGoalsAreRefusedNamingTheLimit) {
  ASSERT_TRUE(CreateDomain(*stub_, "open", OpenMap(64, 64)).ok());
  pb::SubmitTaskRequest request;
  request.mutable_spec()->set_domain("domains/open");
  *request.mutable_spec()->mutable_task() = ManyGoals(101, 64);
  grpc::ClientContext context;
  pb::Job job;
  const grpc::Status s = stub_->SubmitTask(&context, request, &job);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(s.error_message().find("spec.task.goals"), std::string::npos) << s.error_message();
  EXPECT_NE(s.error_message().find("--max_goals"), std::string::npos) << s.error_message();
}

class ManyGoalsTest : public ServiceTest {
 protected:
  ManyGoalsTest() : ServiceTest({"--max_goals=100000"}) {}
};

// 60,000 distinct goals, the last one a repeat: found in linear time (a
// search over the earlier goals took seconds).
TEST_F(ManyGoalsTest, GoalValidationIsLinear) {
  ASSERT_TRUE(CreateDomain(*stub_, "open", OpenMap(300, 300)).ok());
  pb::SubmitTaskRequest request;
  request.mutable_spec()->set_domain("domains/open");
  *request.mutable_spec()->mutable_task() = ManyGoals(60000, 300);
  *request.mutable_spec()->mutable_task()->add_goals() = request.spec().task().goals(0);
  const auto start = std::chrono::steady_clock::now();
  grpc::ClientContext context;
  pb::Job job;
  const grpc::Status s = stub_->SubmitTask(&context, request, &job);
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(s.error_message().find("listed twice"), std::string::npos) << s.error_message();
  EXPECT_LT(seconds, 0.6);  // Linear: about 0.1 s here; quadratic: 1.3 s.
}

class WatcherCapTest : public ServiceTest {
 protected:
  WatcherCapTest() : ServiceTest({"--workers=1", "--max_watchers_per_job=2", "--max_watchers=3"}) {}
};

struct OpenWatch {
  grpc::ClientContext context;
  std::unique_ptr<grpc::ClientReader<pb::JobEvent>> reader;
};

void Close(OpenWatch* watch) {
  watch->context.TryCancel();
  watch->reader->Finish();
}

// Opens a watch and reads its first event (every job has one: QUEUED), so
// the server has admitted it; or returns the status it was refused with.
grpc::Status Open(pb::PolicyReuse::Stub& stub, const std::string& job, OpenWatch* watch) {
  pb::WatchJobRequest request;
  request.set_name(job);
  watch->reader = stub.WatchJob(&watch->context, request);
  pb::JobEvent event;
  if (watch->reader->Read(&event)) return grpc::Status::OK;
  return watch->reader->Finish();
}

TEST_F(WatcherCapTest, WatchersAreCappedPerJobAndInTotal) {
  const pb::Job running = Submit(*stub_, SlowOfficeSpec());
  const pb::Job queued_a = Submit(*stub_, SlowOfficeSpec());
  const pb::Job queued_b = Submit(*stub_, SlowOfficeSpec());
  OpenWatch w[5];
  ASSERT_TRUE(Open(*stub_, queued_a.name(), &w[0]).ok());
  ASSERT_TRUE(Open(*stub_, queued_a.name(), &w[1]).ok());
  grpc::Status s = Open(*stub_, queued_a.name(), &w[2]);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED);
  EXPECT_NE(s.error_message().find("--max_watchers_per_job=2"), std::string::npos)
      << s.error_message();
  ASSERT_TRUE(Open(*stub_, running.name(), &w[3]).ok());
  s = Open(*stub_, queued_b.name(), &w[4]);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED);
  EXPECT_NE(s.error_message().find("--max_watchers=3"), std::string::npos) << s.error_message();
  // A place freed is a place to take.
  Close(&w[0]);
  std::unique_ptr<OpenWatch> again;
  for (int i = 0; i < 100; ++i) {
    again = std::make_unique<OpenWatch>();
    if (Open(*stub_, queued_b.name(), again.get()).ok()) break;
    again.reset();
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  ASSERT_NE(again, nullptr);
  for (auto* open : {&w[1], &w[3], again.get()}) Close(open);
}

class IdleWatchersTest : public ServiceTest {
 protected:
  IdleWatchersTest() : ServiceTest({"--workers=1"}) {}
};

// 100 watchers (the default cap per job) of a queued job wait without
// polling: the server's threads, its one busy worker aside, use almost no
// CPU (polling the store every 50 ms, they used 0.11 s of CPU in 3 s here;
// waiting on the stream registry, 0.00 s).
TEST_F(IdleWatchersTest, WatchersOfAQueuedJobCostNoCpu) {
  const pb::Job running = Submit(*stub_, SlowOfficeSpec());
  WaitForState(*stub_, running.name(), pb::JOB_STATE_RUNNING);
  const pb::Job queued = Submit(*stub_, SlowOfficeSpec());
  constexpr int kWatchers = 100;
  std::vector<std::unique_ptr<OpenWatch>> watches;
  // One watch first, so that the streaming side's threads exist.
  watches.push_back(std::make_unique<OpenWatch>());
  ASSERT_TRUE(Open(*stub_, queued.name(), watches.back().get()).ok());
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  const int threads_before = ThreadCount(server_.pid());
  for (int i = 1; i < kWatchers; ++i) {
    watches.push_back(std::make_unique<OpenWatch>());
    ASSERT_TRUE(Open(*stub_, queued.name(), watches.back().get()).ok()) << i;
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  // A watcher holds no thread (a thread each, before the callback API).
  EXPECT_LE(ThreadCount(server_.pid()) - threads_before, 4)
      << "threads before " << threads_before << ", after " << ThreadCount(server_.pid());
  const double before = CpuSecondsOfIdleThreads(server_.pid());
  std::this_thread::sleep_for(std::chrono::seconds(3));
  const double used = CpuSecondsOfIdleThreads(server_.pid()) - before;
  EXPECT_LT(used, 0.05) << kWatchers << " idle watchers used " << used << " s of CPU in 3 s";

  // And they still hear the end of the job at once when it is cancelled.
  grpc::ClientContext context;
  pb::CancelJobRequest cancel;
  cancel.set_name(queued.name());
  pb::Job out;
  ASSERT_TRUE(stub_->CancelJob(&context, cancel, &out).ok());
  const auto start = std::chrono::steady_clock::now();
  pb::JobEvent event;
  pb::JobEvent last;
  while (watches[0]->reader->Read(&event)) last = event;
  EXPECT_TRUE(watches[0]->reader->Finish().ok());
  EXPECT_EQ(last.state_change().state(), pb::JOB_STATE_CANCELLED);
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(), 1.0);
  for (size_t i = 1; i < watches.size(); ++i) Close(watches[i].get());
}

class JobMemoryTest : public ServiceTest {
 protected:
  // Office tables are 504 states x 4 x 8 bytes = 16 KB; (4 + 4) of them
  // for four candidates are 129 KB, (0 + 4) from scratch 64 KB.
  JobMemoryTest() : ServiceTest({"--max_job_memory_bytes=100000"}) {}
};

TEST_F(JobMemoryTest, AJobTooLargeForTheMemoryLimitIsRefused) {
  ImportOfficeLibrary(*stub_);
  pb::SubmitTaskRequest request;
  *request.mutable_spec() = OfficeSpec(12, 15);
  grpc::ClientContext context;
  pb::Job job;
  const grpc::Status s = stub_->SubmitTask(&context, request, &job);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED);
  EXPECT_NE(s.error_message().find("--max_job_memory_bytes"), std::string::npos)
      << s.error_message();
  pb::JobSpec scratch = OfficeSpec(12, 15);
  scratch.set_from_scratch(true);
  scratch.mutable_total_trials()->set_value(5);
  EXPECT_FALSE(Submit(*stub_, scratch).name().empty());
}

}  // namespace
}  // namespace policy_reuse::testing
