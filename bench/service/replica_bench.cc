// pr_bench_replicas: prserver replicas on one PostgreSQL database against
// one prserver on SQLite, driven over loopback gRPC (docs/performance.md,
// "Replicas").
//
//   jobs    jobs per minute with 1, 2 and 3 replicas (--workers each),
//           submitted round-robin; SQLite: one server with the same workers
//           per server;
//   claim   how long a queued job waits for a claim: start_time minus
//           create_time of jobs submitted one at a time to idle servers
//           (both stamped by prserver on this machine's clock);
//   watch   from a batch of events being stored to a watcher receiving it
//           (WatchJobBatches: receive time minus the time of the message's
//           last event, which the runner takes just before the batch is
//           committed), for a watcher on the replica running the job and
//           one on another replica; SQLite: the watcher on its server.
//
// --pg_uri names an empty PostgreSQL database (the password from
// PGPASSFILE or PGPASSWORD); each replica set is a fresh prserver on it.
// SQLite runs in a temporary directory.
#include <algorithm>
#include <cstdio>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "absl/flags/flag.h"
#include "absl/flags/parse.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/time/clock.h"
#include "absl/time/time.h"
#include "grpcpp/grpcpp.h"
#include "policyreuse/v1/policy_reuse.grpc.pb.h"
#include "tests/support/prserver_process.h"
#include "tests/support/temp_dir.h"

ABSL_FLAG(std::string, pg_uri, "", "An empty PostgreSQL database for the replicas.");
ABSL_FLAG(int, jobs, 60, "jobs: jobs per run.");
ABSL_FLAG(int, trials, 20000, "jobs: trials (K) of each job, from scratch, H = 100.");
ABSL_FLAG(int, workers, 1, "--workers of every server.");
ABSL_FLAG(int, claims, 40, "claim: jobs submitted one at a time.");
ABSL_FLAG(int, watch_trials, 100000, "watch: trials of the watched job (H = 1000, gamma 0).");
ABSL_FLAG(int, max_replicas, 3, "jobs: runs with 1 .. this many replicas.");

namespace {

namespace pb = ::policyreuse::v1;
using policy_reuse::testing::PrserverOptions;
using policy_reuse::testing::PrserverProcess;
using policy_reuse::testing::TempDir;

pb::JobSpec Spec(int trials, uint64_t seed, bool slow) {
  pb::JobSpec spec;
  spec.set_domain("domains/office");
  pb::Cell* goal = spec.mutable_task()->add_goals();
  goal->set_x(12);
  goal->set_y(15);
  spec.mutable_seed()->set_value(seed);
  spec.set_from_scratch(true);
  spec.set_skip_library(true);
  spec.mutable_total_trials()->set_value(trials);
  if (slow) {
    spec.mutable_horizon()->set_value(1000);
    spec.mutable_gamma()->set_value(0);
  }
  return spec;
}

std::string SubmitOrDie(pb::PolicyReuse::Stub& stub, const pb::JobSpec& spec) {
  grpc::ClientContext context;
  context.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(30));
  pb::SubmitTaskRequest request;
  *request.mutable_spec() = spec;
  pb::Job job;
  const grpc::Status s = stub.SubmitTask(&context, request, &job);
  if (!s.ok()) {
    std::fprintf(stderr, "SubmitTask: %s\n", s.error_message().c_str());
    std::exit(1);
  }
  return job.name();
}

pb::Job Get(pb::PolicyReuse::Stub& stub, const std::string& name) {
  grpc::ClientContext context;
  context.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(30));
  pb::GetJobRequest request;
  request.set_name(name);
  pb::Job job;
  (void)stub.GetJob(&context, request, &job);
  return job;
}

bool Ended(const pb::Job& job) {
  return job.state() == pb::JOB_STATE_SUCCEEDED || job.state() == pb::JOB_STATE_FAILED ||
         job.state() == pb::JOB_STATE_CANCELLED;
}

// One GetJob every 5 ms at most, so that polling costs the servers (and
// the database) little.
void AwaitAll(pb::PolicyReuse::Stub& stub, std::vector<std::string> names) {
  const absl::Time deadline = absl::Now() + absl::Minutes(5);
  size_t next = 0;
  while (next < names.size() && absl::Now() < deadline) {
    if (Ended(Get(stub, names[next]))) {
      ++next;
    } else {
      absl::SleepFor(absl::Milliseconds(5));
    }
  }
}

// Servers: `replicas` on the PostgreSQL database, or one on SQLite.
struct Servers {
  TempDir dir;
  std::vector<std::unique_ptr<PrserverProcess>> processes;
  std::vector<std::unique_ptr<pb::PolicyReuse::Stub>> stubs;

  bool Add(const std::string& pg_uri) {
    PrserverOptions options;
    const int i = static_cast<int>(processes.size());
    options.db_path = dir.path() + "/server" + std::to_string(i) + (pg_uri.empty() ? ".db" : "");
    options.flags = {absl::StrCat("--workers=", absl::GetFlag(FLAGS_workers)),
                     "--queue_limit=100000"};
    if (!pg_uri.empty()) options.flags.push_back("--db=" + pg_uri);
    processes.push_back(std::make_unique<PrserverProcess>(options));
    if (absl::Status s = processes.back()->Start(); !s.ok()) {
      std::fprintf(stderr, "prserver: %s\n", std::string(s.message()).c_str());
      return false;
    }
    stubs.push_back(processes.back()->NewStub());
    return true;
  }
};

double Percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<size_t>(p * (v.size() - 1) + 0.5))];
}

void JobsPerMinute(const std::string& label, const std::string& pg_uri, int replicas) {
  Servers servers;
  for (int i = 0; i < replicas; ++i) {
    if (!servers.Add(pg_uri)) return;
  }
  const int jobs = absl::GetFlag(FLAGS_jobs);
  std::vector<std::string> names;
  const absl::Time start = absl::Now();
  for (int i = 0; i < jobs; ++i) {
    names.push_back(SubmitOrDie(*servers.stubs[i % replicas],
                                Spec(absl::GetFlag(FLAGS_trials), 1000 + i, /*slow=*/false)));
  }
  AwaitAll(*servers.stubs[0], names);
  const double seconds = absl::ToDoubleSeconds(absl::Now() - start);
  std::printf("| %s | %d | %d | %.2f | %.0f |\n", label.c_str(), replicas, jobs, seconds,
              jobs * 60.0 / seconds);
}

void ClaimLatency(const std::string& label, const std::string& pg_uri, int replicas) {
  Servers servers;
  for (int i = 0; i < replicas; ++i) {
    if (!servers.Add(pg_uri)) return;
  }
  std::vector<double> ms;
  for (int i = 0; i < absl::GetFlag(FLAGS_claims); ++i) {
    auto& stub = *servers.stubs[i % replicas];
    const std::string name = SubmitOrDie(stub, Spec(10, 2000 + i, /*slow=*/false));
    AwaitAll(stub, {name});
    const pb::Job job = Get(stub, name);
    const auto micros = [](const google::protobuf::Timestamp& t) {
      return t.seconds() * 1e6 + t.nanos() / 1e3;
    };
    ms.push_back((micros(job.start_time()) - micros(job.create_time())) / 1000.0);
  }
  std::printf("| %s | %d | %zu | %.2f | %.2f | %.2f |\n", label.c_str(), replicas, ms.size(),
              Percentile(ms, 0.5), Percentile(ms, 0.99), Percentile(ms, 1.0));
}

constexpr int kCatchUpMessages = 3;

// Per message: receive time minus the time of its last event, in ms.
std::vector<double> WatchLatencies(pb::PolicyReuse::Stub& stub, const std::string& name) {
  grpc::ClientContext context;
  context.set_deadline(std::chrono::system_clock::now() + std::chrono::minutes(5));
  pb::WatchJobBatchesRequest request;
  request.set_name(name);
  auto reader = stub.WatchJobBatches(&context, request);
  pb::WatchJobBatchesResponse message;
  std::vector<double> ms;
  // The first messages catch up with what was stored before the watch
  // began: not a latency.
  for (int skip = 0; skip < kCatchUpMessages && reader->Read(&message); ++skip) {
  }
  while (reader->Read(&message)) {
    const double now = absl::ToUnixMicros(absl::Now());
    const pb::JobEvent& last = message.events(message.events_size() - 1);
    if (!last.has_trial()) continue;
    const double at = last.time().seconds() * 1e6 + last.time().nanos() / 1e3;
    ms.push_back((now - at) / 1000.0);
  }
  (void)reader->Finish();
  return ms;
}

void PrintWatch(const std::string& label, const std::vector<double>& ms) {
  std::printf("| %s | %zu | %.2f | %.2f | %.2f |\n", label.c_str(), ms.size(), Percentile(ms, 0.5),
              Percentile(ms, 0.99), Percentile(ms, 1.0));
}

void WatchAcross(const std::string& pg_uri) {
  Servers servers;
  if (!servers.Add(pg_uri)) return;
  const std::string name =
      SubmitOrDie(*servers.stubs[0], Spec(absl::GetFlag(FLAGS_watch_trials), 77, /*slow=*/true));
  // The job runs on the first server: it was alone when it was claimed.
  const absl::Time deadline = absl::Now() + absl::Seconds(30);
  while (Get(*servers.stubs[0], name).state() == pb::JOB_STATE_QUEUED && absl::Now() < deadline) {
    absl::SleepFor(absl::Milliseconds(2));
  }
  if (!pg_uri.empty() && !servers.Add(pg_uri)) return;
  std::vector<double> local;
  std::vector<double> remote;
  std::thread other;
  if (!pg_uri.empty()) other = std::thread([&] { remote = WatchLatencies(*servers.stubs[1], name); });
  local = WatchLatencies(*servers.stubs[0], name);
  if (other.joinable()) other.join();
  if (pg_uri.empty()) {
    PrintWatch("SQLite, watcher on its server", local);
  } else {
    PrintWatch("PostgreSQL, watcher on the running replica", local);
    PrintWatch("PostgreSQL, watcher on another replica", remote);
  }
}

}  // namespace

int main(int argc, char** argv) {
  absl::ParseCommandLine(argc, argv);
  const std::string pg = absl::GetFlag(FLAGS_pg_uri);
  if (pg.empty()) {
    std::fprintf(stderr, "--pg_uri is needed (an empty PostgreSQL database)\n");
    return 1;
  }
  std::printf("\n| store | servers | jobs | wall s | jobs/min |\n|---|---|---|---|---|\n");
  JobsPerMinute("SQLite", "", 1);
  for (int r = 1; r <= absl::GetFlag(FLAGS_max_replicas); ++r) JobsPerMinute("PostgreSQL", pg, r);
  std::printf(
      "\n| store | servers | jobs | claim p50 ms | claim p99 ms | max ms |\n|---|---|---|---|---|---|\n");
  ClaimLatency("SQLite", "", 1);
  ClaimLatency("PostgreSQL", pg, 1);
  ClaimLatency("PostgreSQL", pg, 3);
  std::printf("\n| watcher | messages | p50 ms | p99 ms | max ms |\n|---|---|---|---|---|\n");
  WatchAcross("");
  WatchAcross(pg);
  return 0;
}
