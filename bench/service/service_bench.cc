// pr_bench_service: end-to-end figures of a real prserver, driven over
// loopback gRPC through the generated client only.
//
//   watch   trial events per second through WatchJob, to 1 and to many
//           watchers (each on its own connection), live and replayed from
//           the store, and the job's own trial rate with and without them;
//   submit  SubmitTask latency (p50/p99/max) and calls/s under many
//           concurrent clients, and the latency of calls rejected with
//           RESOURCE_EXHAUSTED when the queue is full;
//   jobs    jobs per minute with the paper's parameters (K = 2000,
//           K_s = 100, K_r = 1900, H = 100, 4 library policies).
//
// Every scenario starts its own server on a fresh SQLite file in a temporary
// directory, every call has a deadline, and every run is bounded by
// --timeout_seconds, so the program always stops by itself. --quick scales
// everything down to a smoke run of a few seconds.
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <future>
#include <latch>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "absl/flags/flag.h"
#include "absl/flags/parse.h"
#include "absl/flags/usage.h"
#include "absl/status/statusor.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "absl/strings/str_split.h"
#include "absl/time/clock.h"
#include "absl/time/time.h"
#include "bench/service/bench_report.h"
#include "bench/service/process_stats.h"
#include "common/converged_policy.h"
#include "common/environment.h"
#include "common/evaluation.h"
#include "common/office.h"
#include "common/policy_reuse.h"
#include "common/random.h"
#include "grpcpp/grpcpp.h"
#include "policyreuse/v1/policy_reuse.grpc.pb.h"

ABSL_FLAG(bool, quick, false,
          "Smoke run: caps the counts below at small values (a few seconds in all).");
ABSL_FLAG(std::string, scenarios, "watch,submit,jobs",
          "Comma-separated: watch, lone, submit, jobs, idle.");
ABSL_FLAG(int, trials, 100000, "watch: trials (K) of each watched job.");
ABSL_FLAG(int, watchers, 50, "watch: concurrent watchers in the many-watcher runs.");
ABSL_FLAG(bool, watch_replay, true, "watch: also replay a finished job from the store.");
ABSL_FLAG(bool, watch_reuse, true, "watch: also run the jobs that reuse 4 library policies.");
ABSL_FLAG(int, clients, 50, "submit: concurrent clients.");
ABSL_FLAG(int, submits_per_client, 20, "submit: SubmitTask calls per client.");
ABSL_FLAG(int, solo_submits, 200, "submit: calls of the single-client baseline.");
ABSL_FLAG(int, paper_jobs, 60, "jobs: number of jobs with the paper's parameters.");
ABSL_FLAG(int, idle_watchers, 1000, "idle: watchers of a queued job.");
ABSL_FLAG(int, workers, 2, "--workers of the server (and threads of the in-process baseline).");
ABSL_FLAG(int, timeout_seconds, 300, "Deadline of each measured run; it is abandoned after.");
ABSL_FLAG(int, converge_trials_per_alpha, 20000,
          "Trials per learning-rate step when learning the 4 library policies.");
ABSL_FLAG(std::string, prserver, PRSERVER_PATH, "The prserver binary.");
ABSL_FLAG(std::string, server_flags, "",
          "Comma-separated extra flags for every server started, e.g. --stream_nice=0.");
ABSL_FLAG(int, client_nice, 0,
          "watch: nice value of the watcher threads (e.g. 19: as if the clients ran on other "
          "machines, not on the server's cores).");
ABSL_FLAG(int, client_cpu_shares, 0,
          "watch: if > 0, the watcher threads run in a CPU cgroup of their own with these "
          "cpu.shares (cgroup v1, root only; the rest of the machine has 1024): on a 2-core "
          "machine, 50 or 200 client threads even at nice 19 outweigh a job thread at nice 5, "
          "which clients on other machines would not.");
ABSL_FLAG(int, lone_rounds, 5,
          "lone: rounds, each the same job in the service (no watcher) and then in-process.");
ABSL_FLAG(bool, watch_batches, false,
          "watch: watchers use WatchJobBatches (many events a message) instead of WatchJob.");

namespace {

namespace pb = ::policyreuse::v1;
using policy_reuse::bench::BenchServer;
using policy_reuse::bench::BenchServerOptions;
using policy_reuse::bench::Count;
using policy_reuse::bench::CpuBetween;
using policy_reuse::bench::CpuSample;
using policy_reuse::bench::CpuUse;
using policy_reuse::bench::Fixed;
using policy_reuse::bench::Mean;
using policy_reuse::bench::OwnStub;
using policy_reuse::bench::Percentile;
using policy_reuse::bench::SampleCpu;
using policy_reuse::bench::Table;
using Stub = pb::PolicyReuse::Stub;

struct Config {
  int trials = 0;
  int watchers = 0;
  int clients = 0;
  int submits_per_client = 0;
  int solo_submits = 0;
  int paper_jobs = 0;
  int workers = 0;
  absl::Duration timeout;
  int converge_trials_per_alpha = 0;
  std::string prserver;
  std::vector<std::string> server_flags;
  bool watch_batches = false;
  int client_nice = 0;
  std::string client_cgroup;  // The cgroup's tasks file, when --client_cpu_shares.
  int lone_rounds = 0;
};

// A server's flags: `own`, then --server_flags.
std::vector<std::string> Flags(const Config& config, std::vector<std::string> own) {
  own.insert(own.end(), config.server_flags.begin(), config.server_flags.end());
  return own;
}

constexpr char kCpuCgroupRoot[] = "/sys/fs/cgroup/cpu";

std::string ClientCgroupDir() {
  return absl::StrCat(kCpuCgroupRoot, "/pr_bench_clients_", getpid());
}

// A cgroup v1 CPU group for the watcher threads with `shares`; its tasks
// file, or "" (after saying why) when it cannot be made.
std::string ClientCgroup(int shares) {
  const std::string dir = ClientCgroupDir();
  if (mkdir(dir.c_str(), 0755) != 0 && errno != EEXIST) {
    std::printf("- --client_cpu_shares: cannot make %s (%s); clients run as usual\n", dir.c_str(),
                std::strerror(errno));
    return "";
  }
  std::ofstream(dir + "/cpu.shares") << shares << "\n";
  return dir + "/tasks";
}

Config ConfigFromFlags() {
  Config c;
  c.trials = absl::GetFlag(FLAGS_trials);
  c.watchers = absl::GetFlag(FLAGS_watchers);
  c.clients = absl::GetFlag(FLAGS_clients);
  c.submits_per_client = absl::GetFlag(FLAGS_submits_per_client);
  c.solo_submits = absl::GetFlag(FLAGS_solo_submits);
  c.paper_jobs = absl::GetFlag(FLAGS_paper_jobs);
  c.workers = std::max(1, absl::GetFlag(FLAGS_workers));
  c.timeout = absl::Seconds(std::max(1, absl::GetFlag(FLAGS_timeout_seconds)));
  c.converge_trials_per_alpha = absl::GetFlag(FLAGS_converge_trials_per_alpha);
  c.prserver = absl::GetFlag(FLAGS_prserver);
  for (absl::string_view f :
       absl::StrSplit(absl::GetFlag(FLAGS_server_flags), ',', absl::SkipEmpty()))
    c.server_flags.emplace_back(f);
  c.watch_batches = absl::GetFlag(FLAGS_watch_batches);
  c.client_nice = absl::GetFlag(FLAGS_client_nice);
  if (const int shares = absl::GetFlag(FLAGS_client_cpu_shares); shares > 0) {
    c.client_cgroup = ClientCgroup(shares);
  }
  c.lone_rounds = std::max(1, absl::GetFlag(FLAGS_lone_rounds));
  if (absl::GetFlag(FLAGS_quick)) {
    c.trials = std::min(c.trials, 5000);
    c.watchers = std::min(c.watchers, 5);
    c.clients = std::min(c.clients, 5);
    c.submits_per_client = std::min(c.submits_per_client, 5);
    c.solo_submits = std::min(c.solo_submits, 20);
    c.paper_jobs = std::min(c.paper_jobs, 6);
    c.timeout = std::min(c.timeout, absl::Seconds(60));
    c.converge_trials_per_alpha = std::min(c.converge_trials_per_alpha, 2000);
  }
  c.trials = std::max(1, c.trials);
  c.watchers = std::max(0, c.watchers);
  c.clients = std::max(0, c.clients);
  c.submits_per_client = std::max(0, c.submits_per_client);
  c.solo_submits = std::max(0, c.solo_submits);
  c.paper_jobs = std::max(0, c.paper_jobs);
  return c;
}

// --- Small helpers ---

double WallNow() { return absl::ToDoubleSeconds(absl::Now() - absl::UnixEpoch()); }
double TimestampSeconds(const google::protobuf::Timestamp& t) {
  return static_cast<double>(t.seconds()) + t.nanos() * 1e-9;
}

bool IsTerminal(pb::JobState s) {
  return s == pb::JOB_STATE_SUCCEEDED || s == pb::JOB_STATE_FAILED || s == pb::JOB_STATE_CANCELLED;
}

std::string Describe(const grpc::Status& s) {
  return absl::StrCat("code ", static_cast<int>(s.error_code()), ": ", s.error_message());
}

void SetDeadline(grpc::ClientContext& context, absl::Duration timeout) {
  context.set_deadline(absl::ToChronoTime(absl::Now() + timeout));
}

pb::Task TaskAt(int x, int y) {
  pb::Task task;
  pb::Cell* c = task.add_goals();
  c->set_x(x);
  c->set_y(y);
  return task;
}

// A job on Omega, the paper's new task, with a fixed seed.
pb::JobSpec OmegaSpec(uint64_t seed) {
  const policy_reuse::Task omega = policy_reuse::OfficeTaskOmega();
  pb::JobSpec spec;
  spec.set_domain("domains/office");
  *spec.mutable_task() = TaskAt(omega.goals[0].x, omega.goals[0].y);
  spec.mutable_seed()->set_value(seed);
  return spec;
}

absl::StatusOr<pb::Job> Submit(Stub& stub, const pb::JobSpec& spec) {
  pb::SubmitTaskRequest request;
  *request.mutable_spec() = spec;
  grpc::ClientContext context;
  SetDeadline(context, absl::Seconds(30));
  pb::Job job;
  grpc::Status s = stub.SubmitTask(&context, request, &job);
  if (!s.ok()) return absl::UnknownError(absl::StrCat("SubmitTask: ", Describe(s)));
  return job;
}

absl::StatusOr<pb::Job> GetJob(Stub& stub, const std::string& name) {
  pb::GetJobRequest request;
  request.set_name(name);
  grpc::ClientContext context;
  SetDeadline(context, absl::Seconds(30));
  pb::Job job;
  grpc::Status s = stub.GetJob(&context, request, &job);
  if (!s.ok()) return absl::UnknownError(absl::StrCat("GetJob: ", Describe(s)));
  return job;
}

void CancelQuietly(Stub& stub, const std::string& name) {
  pb::CancelJobRequest request;
  request.set_name(name);
  grpc::ClientContext context;
  SetDeadline(context, absl::Seconds(15));
  pb::Job job;
  stub.CancelJob(&context, request, &job);
}

// Polls each job in turn (they run in submission order) until all have
// ended or `deadline` passes. Returns the final jobs, in order.
absl::StatusOr<std::vector<pb::Job>> WaitAllTerminal(Stub& stub,
                                                     const std::vector<std::string>& names,
                                                     absl::Time deadline,
                                                     absl::Duration poll = absl::Milliseconds(20)) {
  std::vector<pb::Job> done;
  done.reserve(names.size());
  size_t next = 0;
  while (next < names.size()) {
    auto job = GetJob(stub, names[next]);
    if (!job.ok()) return job.status();
    if (IsTerminal(job->state())) {
      done.push_back(*std::move(job));
      ++next;
      continue;
    }
    if (absl::Now() > deadline) {
      return absl::DeadlineExceededError(
          absl::StrCat(next, " of ", names.size(), " jobs ended before the deadline; ", names[next],
                       " is ", pb::JobState_Name(job->state())));
    }
    absl::SleepFor(poll);
  }
  return done;
}

// Whether any job is still queued or running.
absl::StatusOr<bool> AnyActive(Stub& stub) {
  for (const pb::JobState state : {pb::JOB_STATE_QUEUED, pb::JOB_STATE_RUNNING}) {
    pb::ListJobsRequest request;
    request.set_page_size(1);
    request.set_state(state);
    grpc::ClientContext context;
    SetDeadline(context, absl::Seconds(30));
    pb::ListJobsResponse response;
    grpc::Status s = stub.ListJobs(&context, request, &response);
    if (!s.ok()) return absl::UnknownError(absl::StrCat("ListJobs: ", Describe(s)));
    if (response.jobs_size() > 0) return true;
  }
  return false;
}

// The converged policies of Omega_1..Omega_4, learned once, in parallel.
const std::vector<policy_reuse::QTable>& PastPolicies(int trials_per_alpha) {
  static std::vector<policy_reuse::QTable>* cache = nullptr;
  if (cache != nullptr) return *cache;
  std::vector<std::future<policy_reuse::QTable>> futures;
  for (int i = 1; i <= 4; ++i) {
    futures.push_back(std::async(std::launch::async, [i, trials_per_alpha] {
      policy_reuse::Environment env = *policy_reuse::Environment::Create(
          policy_reuse::OfficeMap(), policy_reuse::OfficePastTask(i));
      policy_reuse::ConvergenceSchedule schedule;
      schedule.trials_per_alpha = trials_per_alpha;
      return policy_reuse::LearnConvergedPolicy(env, 100 + i, schedule);
    }));
  }
  cache = new std::vector<policy_reuse::QTable>;
  for (auto& f : futures) cache->push_back(f.get());
  return *cache;
}

// Imports Pi_1..Pi_4 as policies/omega1..omega4; returns their names.
absl::StatusOr<std::vector<std::string>> ImportLibrary(Stub& stub, int trials_per_alpha) {
  const auto& tables = PastPolicies(trials_per_alpha);
  std::vector<std::string> names;
  for (int i = 1; i <= 4; ++i) {
    const policy_reuse::Task task = policy_reuse::OfficePastTask(i);
    const policy_reuse::QTable& q = tables[i - 1];
    pb::ImportPolicyRequest request;
    request.set_policy_id(absl::StrCat("omega", i));
    pb::Policy* p = request.mutable_policy();
    p->set_domain("domains/office");
    *p->mutable_task() = TaskAt(task.goals[0].x, task.goals[0].y);
    p->mutable_q_table()->set_num_states(q.num_states());
    p->mutable_q_table()->mutable_values()->Assign(q.values().begin(), q.values().end());
    grpc::ClientContext context;
    SetDeadline(context, absl::Seconds(30));
    pb::Policy response;
    auto writer = stub.ImportPolicy(&context, &response);
    writer->Write(request);  // One message: the table is small and inline.
    writer->WritesDone();
    grpc::Status s = writer->Finish();
    if (!s.ok()) return absl::UnknownError(absl::StrCat("ImportPolicy: ", Describe(s)));
    names.push_back(response.name());
  }
  return names;
}

// The same run as a job's, in this process with no service around it:
// RunPolicyReuse and the 1000-trial greedy test, seeded as the server seeds.
struct CoreRun {
  double seconds = 0;
  int chosen = -1;
  double test_gain = 0;
};

CoreRun RunInProcess(const pb::JobSpec& spec, const std::vector<policy_reuse::QTable>* candidates) {
  const auto start = std::chrono::steady_clock::now();
  policy_reuse::Environment env = *policy_reuse::Environment::Create(
      policy_reuse::OfficeMap(), policy_reuse::OfficeTaskOmega());
  policy_reuse::PolicyReuseConfig config;
  config.learning.horizon = spec.has_horizon() ? spec.horizon().value() : 100;
  std::vector<const policy_reuse::QTable*> pointers;
  if (candidates != nullptr) {
    for (const auto& q : *candidates) pointers.push_back(&q);
    config.selection_trials = spec.selection_trials().value();
    config.reuse_trials = spec.total_trials().value() - config.selection_trials;
  } else {
    config.selection_trials = 0;
    config.reuse_trials = spec.total_trials().value();
  }
  policy_reuse::Rng rng = policy_reuse::MakeRng(spec.seed().value(), 0);
  auto result = policy_reuse::RunPolicyReuse(env, pointers, config, rng);
  CoreRun run;
  if (!result.ok()) return run;
  policy_reuse::Rng test_rng = policy_reuse::MakeRng(spec.seed().value(), 1);
  const auto test = policy_reuse::TestGreedy(env, result->learned, config.learning, 1000, test_rng);
  run.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  run.chosen = result->chosen;
  run.test_gain = test.mean_gain;
  return run;
}

std::string CpuCell(const CpuUse& u) {
  return absl::StrCat(Fixed(u.server, 1), " / ", Fixed(u.client, 1), " / ", Fixed(u.other, 1), " (",
                      Fixed(u.other_nice, 1), ")");
}

// --- watch ---

// A job's progress as seen by polling GetJob every few milliseconds: when
// each trials_done value was first seen. (The server's own time stamps,
// create_time, end_time and JobEvent.time, have whole-second resolution, far
// too coarse for these figures; see docs/performance.md.)
struct Progress {
  double submitted = 0;  // Unix s, just before SubmitTask.
  double ended = 0;      // The first poll that saw the job ended; 0 if none did.
  std::vector<std::pair<double, int>> samples;  // (time, trials_done), increasing.
  std::optional<pb::Job> last;                  // The last job polled.
  std::vector<double> poll_ms;                  // How long each GetJob took.

  // When a poll first saw trial `trial` stored; 0 if none did.
  double StoredAt(int trial) const {
    auto it = std::lower_bound(samples.begin(), samples.end(), trial,
                               [](const auto& s, int t) { return s.second < t; });
    return it == samples.end() ? 0 : it->first;
  }
};

constexpr absl::Duration kPollInterval = absl::Milliseconds(10);

void PollJob(Stub& stub, const std::string& name, absl::Time deadline, Progress& progress) {
  for (;;) {
    const double asked = WallNow();
    auto job = GetJob(stub, name);
    const double now = WallNow();
    if (!job.ok()) return;
    progress.poll_ms.push_back((now - asked) * 1e3);
    const int done = job->progress().trials_done();
    if (progress.samples.empty() || done > progress.samples.back().second) {
      progress.samples.emplace_back(now, done);
    }
    const bool ended = IsTerminal(job->state());
    progress.last = *std::move(job);
    if (ended) {
      progress.ended = now;
      return;
    }
    if (absl::Now() > deadline) return;
    absl::SleepFor(kPollInterval);
  }
}

struct WatchOutcome {
  int64_t events = 0;
  double start = 0;  // Unix s, when the call began.
  double end = 0;    // When the stream ended.
  bool gapless = true;
  grpc::Status status;
  std::vector<std::pair<int, double>> received;  // (trial, time) of every stride-th trial.
};

WatchOutcome WatchToEnd(Stub& stub, const std::string& job, int stride, absl::Time deadline,
                        bool batches) {
  WatchOutcome out;
  grpc::ClientContext context;
  context.set_deadline(absl::ToChronoTime(deadline));
  out.start = WallNow();
  int64_t expected = 1;
  const auto take = [&](const pb::JobEvent& event) {
    ++out.events;
    if (event.sequence() != expected) out.gapless = false;
    expected = event.sequence() + 1;
    if (event.has_trial() && event.trial().trial() % stride == 0) {
      out.received.emplace_back(event.trial().trial(), WallNow());
    }
  };
  if (batches) {
    pb::WatchJobBatchesRequest request;
    request.set_name(job);
    auto reader = stub.WatchJobBatches(&context, request);
    pb::WatchJobBatchesResponse response;
    while (reader->Read(&response)) {
      for (const pb::JobEvent& event : response.events()) take(event);
    }
    out.status = reader->Finish();
  } else {
    pb::WatchJobRequest request;
    request.set_name(job);
    auto reader = stub.WatchJob(&context, request);
    pb::JobEvent event;
    while (reader->Read(&event)) take(event);
    out.status = reader->Finish();
  }
  out.end = WallNow();
  return out;
}

struct WatchRun {
  std::string label;
  int watchers = 0;
  bool replay = false;
  std::vector<WatchOutcome> outcomes;
  Progress progress;  // Of the watched job; empty for a replay.
  std::optional<policy_reuse::bench::ThreadTimes> job_thread;  // The worker that ran it.
  CpuUse cpu;
  std::string error;
};

// Submits `spec` (or, when null, replays the finished `replay_job`) and has
// `n` watchers, each on its own connection, watch it from sequence 0 until
// the stream ends, while one more thread polls GetJob for its progress.
WatchRun RunWatched(const BenchServer& server, Stub& control, const Config& config,
                    std::string label, const pb::JobSpec* spec, const std::string& replay_job,
                    int n) {
  WatchRun run;
  run.label = std::move(label);
  run.watchers = n;
  run.replay = spec == nullptr;
  std::vector<std::unique_ptr<Stub>> stubs;
  for (int i = 0; i < n; ++i) {
    stubs.push_back(OwnStub(server));
    if (stubs.back() == nullptr) {
      run.error = "cannot open a watcher channel";
      return run;
    }
  }
  const int stride = std::max(1, config.trials / 1000);
  const absl::Time deadline = absl::Now() + config.timeout;
  std::string job_name = replay_job;
  run.outcomes.resize(n);
  std::latch go(1);
  std::vector<std::thread> threads;
  threads.reserve(n);
  for (int i = 0; i < n; ++i) {
    threads.emplace_back([&, i] {
      // As if the clients ran on other machines: below the server.
      if (config.client_nice > 0) {
        (void)setpriority(PRIO_PROCESS, static_cast<id_t>(syscall(SYS_gettid)), config.client_nice);
      }
      if (!config.client_cgroup.empty()) {
        std::ofstream(config.client_cgroup) << syscall(SYS_gettid) << "\n";
      }
      go.wait();
      if (!job_name.empty())
        run.outcomes[i] = WatchToEnd(*stubs[i], job_name, stride, deadline, config.watch_batches);
    });
  }
  const CpuSample before = SampleCpu(server.pid());
  const auto threads_before = policy_reuse::bench::SampleThreads(server.pid());
  if (spec != nullptr) {
    run.progress.submitted = WallNow();
    auto job = Submit(control, *spec);
    if (job.ok()) {
      job_name = job->name();
    } else {
      run.error = std::string(job.status().message());
    }
  }
  go.count_down();
  if (spec != nullptr && !job_name.empty()) {
    PollJob(control, job_name, deadline, run.progress);
    // Job workers keep the process's own name (gRPC names its threads).
    const auto threads_after = policy_reuse::bench::SampleThreads(server.pid());
    const auto main_thread = threads_after.find(server.pid());
    run.job_thread = policy_reuse::bench::BusiestThread(
        threads_before, threads_after,
        main_thread == threads_after.end() ? "prserver" : main_thread->second.name);
  }
  for (auto& t : threads) t.join();
  run.cpu = CpuBetween(before, SampleCpu(server.pid()));
  for (const auto& o : run.outcomes) {
    if (!o.status.ok() && run.error.empty()) run.error = "watch: " + Describe(o.status);
    if (!o.gapless && run.error.empty()) run.error = "watch: a gap or duplicate in sequences";
  }
  if (spec != nullptr && run.progress.last.has_value()) {
    const pb::Job& job = *run.progress.last;
    if (!IsTerminal(job.state())) {
      CancelQuietly(control, job_name);
      if (run.error.empty()) run.error = "the job did not end in time; cancelled";
    } else if (job.state() != pb::JOB_STATE_SUCCEEDED && run.error.empty()) {
      run.error = absl::StrCat("job ", pb::JobState_Name(job.state()), ": ", job.error().message());
    }
  } else if (spec != nullptr && run.error.empty()) {
    run.error = "GetJob failed";
  }
  return run;
}

// How long `job` ran by the server's own account: from its claim to its end.
double RanSeconds(const pb::Job& job) {
  return TimestampSeconds(job.end_time()) - TimestampSeconds(job.start_time());
}

// The watched job's trials/s by that account; 0 when it did not succeed or
// was a replay.
double JobTrialRate(const WatchRun& run) {
  const Progress& p = run.progress;
  if (run.replay || !p.last.has_value() || p.last->state() != pb::JOB_STATE_SUCCEEDED) return 0;
  const double ran = RanSeconds(*p.last);
  return ran > 0 ? p.last->spec().total_trials().value() / ran : 0;
}

void AddWatchRow(Table& table, const WatchRun& run) {
  std::vector<std::string> row = {run.label, std::to_string(run.watchers)};
  double first_start = 1e300, last_end = 0, total = 0;
  std::vector<double> per_watcher;
  std::vector<double> lags;
  for (const auto& o : run.outcomes) {
    first_start = std::min(first_start, o.start);
    last_end = std::max(last_end, o.end);
    total += static_cast<double>(o.events);
    per_watcher.push_back(o.end > o.start ? o.events / (o.end - o.start) : 0);
    for (const auto& [trial, at] : o.received) {
      const double stored = run.progress.StoredAt(trial);
      if (stored > 0) lags.push_back(std::max(0.0, at - stored) * 1e3);
    }
  }
  if (run.outcomes.empty()) {
    row.insert(row.end(), {"-", "-", "-"});
  } else {
    const double min_rate = *std::min_element(per_watcher.begin(), per_watcher.end());
    row.push_back(Count(static_cast<double>(run.outcomes[0].events)));
    row.push_back(run.outcomes.size() == 1
                      ? Count(per_watcher[0])
                      : absl::StrCat(Count(Mean(per_watcher)), " (min ", Count(min_rate), ")"));
    row.push_back(Count(total / (last_end - first_start)));
  }
  const Progress& p = run.progress;
  if (!run.replay && p.ended > 0 && p.last->state() == pb::JOB_STATE_SUCCEEDED) {
    // The job's own rate is the server's account of it, from its claim to
    // its end (Job.start_time, end_time). A poller in this process sees the
    // end later: its gRPC events can wait on a poller thread that is one of
    // the nice-19 watcher threads (see "GetJob p50 / max").
    const double ran = RanSeconds(*p.last);
    const double seen = p.ended - p.submitted;
    row.push_back(Count(JobTrialRate(run)));
    row.push_back(absl::StrCat(Fixed(ran, 2), " / ", Fixed(seen, 2)));
    row.push_back(
        run.job_thread.has_value()
            ? absl::StrCat(
                  Fixed(run.job_thread->on_cpu, 2), " / ", Fixed(run.job_thread->waiting, 2), " / ",
                  Fixed(std::max(0.0, ran - run.job_thread->on_cpu - run.job_thread->waiting), 2))
            : "-");
    std::vector<double> polls = p.poll_ms;  // Percentile sorts it: back() is the max.
    row.push_back(polls.empty() ? "-"
                                : absl::StrCat(Fixed(Percentile(polls, 0.5), 1), " / ",
                                               Fixed(polls.back(), 0)));
    row.push_back(run.outcomes.empty() ? "-" : Fixed((last_end - p.ended) * 1e3, 0));
  } else {
    row.insert(row.end(), {"-", "-", "-", "-", "-"});
  }
  if (lags.empty()) {
    row.push_back("-");
  } else {
    const double p50 = Percentile(lags, 0.5), p99 = Percentile(lags, 0.99);
    row.push_back(absl::StrCat(Fixed(p50, 0), " / ", Fixed(p99, 0), " / ", Fixed(lags.back(), 0)));
  }
  row.push_back(CpuCell(run.cpu));
  row.push_back(run.error.empty() ? "ok" : run.error);
  table.AddRow(std::move(row));
}

void AddCoreRow(Table& table, const std::string& label, int trials, const CoreRun& run) {
  table.AddRow({label, "-", "-", "-", "-", Count(trials / run.seconds), Fixed(run.seconds, 2),
                Fixed(run.seconds, 2) + " / - / -", "-", "-", "-", "-", "ok"});
}

// Starts `server` and imports the converged office library Pi1..Pi4 (their
// names into `library`); null (after saying why) when either fails.
std::unique_ptr<Stub> StartWithLibrary(BenchServer& server, const Config& config,
                                       std::vector<std::string>* library) {
  if (auto s = server.Start(); !s.ok()) {
    std::printf("cannot start prserver: %s\n", std::string(s.message()).c_str());
    return nullptr;
  }
  auto control = OwnStub(server);
  auto imported = ImportLibrary(*control, config.converge_trials_per_alpha);
  if (!imported.ok()) {
    std::printf("%s\n", std::string(imported.status().message()).c_str());
    return nullptr;
  }
  *library = *std::move(imported);
  return control;
}

int ScenarioWatch(const Config& config) {
  std::printf("\n## watch: trial events through WatchJob (K = %d per job)\n\n", config.trials);
  BenchServer server(BenchServerOptions(
      config.prserver, Flags(config, {absl::StrCat("--workers=", config.workers)})));
  std::vector<std::string> library;
  auto control = StartWithLibrary(server, config, &library);
  if (control == nullptr) return 1;
  Table table({"run", "watchers", "events each", "events/s per watcher", "events/s all watchers",
               "job trials/s", "job s: ran / seen by poller",
               "job thread on CPU / waiting for CPU / other s", "GetJob p50 / max ms",
               "last watcher done after job ms", "lag behind store p50 / p99 / max ms",
               "CPU s server / bench / other (nice)", "status"});
  pb::JobSpec scratch = OmegaSpec(11);
  scratch.set_from_scratch(true);
  scratch.set_skip_library(true);
  scratch.mutable_total_trials()->set_value(config.trials);
  pb::JobSpec reuse = OmegaSpec(11);
  reuse.set_skip_library(true);
  reuse.mutable_total_trials()->set_value(config.trials);
  reuse.mutable_selection_trials()->set_value(std::min(100, config.trials));
  for (const auto& name : library) reuse.add_candidate_policies(name);

  int failures = 0;
  const auto add = [&](const WatchRun& run) {
    failures += run.error.empty() ? 0 : 1;
    AddWatchRow(table, run);
  };
  AddCoreRow(table, "from scratch, in-process core (no service)", config.trials,
             RunInProcess(scratch, nullptr));
  const WatchRun alone =
      RunWatched(server, *control, config, "from scratch, no watcher", &scratch, "", 0);
  add(alone);
  add(RunWatched(server, *control, config, "from scratch, live", &scratch, "", 1));
  const WatchRun many =
      RunWatched(server, *control, config, "from scratch, live", &scratch, "", config.watchers);
  add(many);
  std::string ratios;
  if (JobTrialRate(alone) > 0 && JobTrialRate(many) > 0) {
    ratios = absl::StrFormat("\njob trials/s with %d watchers / alone (from scratch): %.2f\n",
                             config.watchers, JobTrialRate(many) / JobTrialRate(alone));
  }
  if (absl::GetFlag(FLAGS_watch_replay) && many.progress.last.has_value() &&
      many.progress.last->state() == pb::JOB_STATE_SUCCEEDED) {
    const std::string finished = many.progress.last->name();
    add(RunWatched(server, *control, config, "replay of a finished job (store)", nullptr, finished,
                   1));
    add(RunWatched(server, *control, config, "replay of a finished job (store)", nullptr, finished,
                   config.watchers));
  }
  if (absl::GetFlag(FLAGS_watch_reuse)) {
    AddCoreRow(table, "reuse of 4 policies, in-process core", config.trials,
               RunInProcess(reuse, &PastPolicies(config.converge_trials_per_alpha)));
    add(RunWatched(server, *control, config, "reuse of 4 policies, no watcher", &reuse, "", 0));
    add(RunWatched(server, *control, config, "reuse of 4 policies, live", &reuse, "", 1));
    add(RunWatched(server, *control, config, "reuse of 4 policies, live", &reuse, "",
                   config.watchers));
  }
  std::printf("%s%s", table.ToString().c_str(), ratios.c_str());
  std::printf(
      "\nevents each: every event of the job (trials, state changes, scores). events/s per "
      "watcher: events / (stream end - call start), mean and slowest. job trials/s: K / ran, "
      "where ran is the server's own account of the job, Job.end_time - Job.start_time (from "
      "its claim to its end; it includes the 1000-trial greedy test, as the in-process rows "
      "do). seen by poller: from just before SubmitTask to the first GetJob poll (every %s) "
      "that saw the job ended. GetJob: how long each of those polls took; in this process "
      "their replies can wait for a gRPC poller thread that is one of the watchers' (niced) "
      "threads. last watcher done: when the last stream ended, after that poll. lag behind "
      "store: "
      "when a watcher received trial k minus when a poll first saw trials_done >= k (every "
      "%d-th trial; resolution about one poll interval). job thread: the server worker that "
      "ran the job, from /proc/<pid>/task/<tid>/schedstat: on a CPU, runnable but waiting for "
      "a CPU, and the rest of ran (blocked on locks or I/O). CPU: seconds used during the run by "
      "prserver, by this program (watchers, "
      "poller) and by the rest of the machine (in parentheses: niced processes, i.e. other "
      "developers' builds). Server: %s.\n",
      absl::FormatDuration(kPollInterval).c_str(), std::max(1, config.trials / 1000),
      policy_reuse::bench::Footprint(server.pid()).c_str());
  return failures;
}

// --- lone ---

// The in-process run of `spec` (from scratch) on a thread of its own at
// `nice`, and the CPU time that thread used.
CoreRun RunInProcessAtNice(const pb::JobSpec& spec, int nice, double* cpu_seconds) {
  CoreRun run;
  std::thread([&] {
    (void)setpriority(PRIO_PROCESS, static_cast<id_t>(syscall(SYS_gettid)), nice);
    timespec before{}, after{};
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &before);
    run = RunInProcess(spec, nullptr);
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &after);
    *cpu_seconds = static_cast<double>(after.tv_sec - before.tv_sec) +
                   static_cast<double>(after.tv_nsec - before.tv_nsec) * 1e-9;
  }).join();
  return run;
}

std::string MedianAndRange(std::vector<double> values) {
  std::sort(values.begin(), values.end());
  return absl::StrCat(Fixed(Percentile(values, 0.5), 2), " (", Fixed(values.front(), 2), " - ",
                      Fixed(values.back(), 2), ")");
}

// A lone job (from scratch, no watcher) against the in-process core,
// alternated round by round so that both meet the same machine. The
// in-process run's thread takes the nice value the server's job thread had
// (--worker_nice), so both compete for the CPU alike with whatever else
// runs.
int ScenarioLone(const Config& config) {
  std::printf("\n## lone: a job with no watcher against the in-process core (K = %d)\n\n",
              config.trials);
  BenchServer server(BenchServerOptions(
      config.prserver, Flags(config, {absl::StrCat("--workers=", config.workers)})));
  if (auto s = server.Start(); !s.ok()) {
    std::printf("cannot start prserver: %s\n", std::string(s.message()).c_str());
    return 1;
  }
  auto control = OwnStub(server);
  pb::JobSpec scratch = OmegaSpec(11);
  scratch.set_from_scratch(true);
  scratch.set_skip_library(true);
  scratch.mutable_total_trials()->set_value(config.trials);
  Table table({"round", "service s", "job thread on CPU / waiting s", "job thread nice",
               "in-process s", "in-process CPU s", "trials/s ratio", "CPU ratio", "status"});
  std::vector<double> wall_ratios, cpu_ratios;
  int failures = 0;
  for (int round = 1; round <= config.lone_rounds; ++round) {
    const WatchRun job = RunWatched(server, *control, config, "lone", &scratch, "", 0);
    const Progress& p = job.progress;
    if (!job.error.empty() || p.ended <= 0 || !job.job_thread.has_value()) {
      ++failures;
      table.AddRow({std::to_string(round), "-", "-", "-", "-", "-", "-", "-",
                    job.error.empty() ? "no job thread seen" : job.error});
      continue;
    }
    double core_cpu = 0;
    const CoreRun core = RunInProcessAtNice(scratch, job.job_thread->nice, &core_cpu);
    const double service_s = p.ended - p.submitted;
    wall_ratios.push_back(core.seconds / service_s);
    cpu_ratios.push_back(core_cpu / job.job_thread->on_cpu);
    table.AddRow(
        {std::to_string(round), Fixed(service_s, 2),
         absl::StrCat(Fixed(job.job_thread->on_cpu, 2), " / ", Fixed(job.job_thread->waiting, 2)),
         std::to_string(job.job_thread->nice), Fixed(core.seconds, 2), Fixed(core_cpu, 2),
         Fixed(wall_ratios.back(), 2), Fixed(cpu_ratios.back(), 2), "ok"});
  }
  std::printf("%s", table.ToString().c_str());
  if (!wall_ratios.empty()) {
    std::printf("\nservice / in-process, median (range) of %zu rounds: trials/s %s, CPU %s\n",
                wall_ratios.size(), MedianAndRange(wall_ratios).c_str(),
                MedianAndRange(cpu_ratios).c_str());
  }
  std::printf(
      "\nservice s: from just before SubmitTask to the first GetJob poll (every 10 ms) that saw "
      "the job ended, as in the watch scenario. trials/s ratio: in-process s / service s. CPU "
      "ratio: the in-process thread's CPU time / the job thread's (schedstat). Server: %s.\n",
      policy_reuse::bench::Footprint(server.pid()).c_str());
  return failures;
}

// --- submit ---

struct SubmitPhase {
  std::vector<double> latency_ms;
  std::map<int, int> codes;  // grpc::StatusCode -> calls.
  double start = 0;          // Unix s.
  double seconds = 0;
  CpuUse cpu;
  std::vector<std::string> jobs;  // Submitted, in no particular order.
  std::string first_error;
};

// `clients` threads, each on its own connection, each making `per_client`
// SubmitTask calls one after another, all starting together.
SubmitPhase RunSubmitters(const BenchServer& server, int clients, int per_client,
                          const pb::JobSpec& base) {
  SubmitPhase phase;
  std::vector<std::unique_ptr<Stub>> stubs;
  for (int i = 0; i < clients; ++i) {
    stubs.push_back(OwnStub(server));
    if (stubs.back() == nullptr) {
      phase.first_error = "cannot open a client channel";
      return phase;
    }
  }
  struct PerClient {
    std::vector<double> latency_ms;
    std::vector<int> codes;
    std::vector<std::string> jobs;
    std::string first_error;
  };
  std::vector<PerClient> results(clients);
  std::latch go(clients + 1);
  std::vector<std::thread> threads;
  threads.reserve(clients);
  for (int c = 0; c < clients; ++c) {
    threads.emplace_back([&, c] {
      PerClient& mine = results[c];
      go.arrive_and_wait();
      for (int j = 0; j < per_client; ++j) {
        pb::SubmitTaskRequest request;
        *request.mutable_spec() = base;
        request.mutable_spec()->mutable_seed()->set_value(1000003ULL * c + j);
        grpc::ClientContext context;
        SetDeadline(context, absl::Seconds(30));
        pb::Job job;
        const auto t0 = std::chrono::steady_clock::now();
        grpc::Status s = stubs[c]->SubmitTask(&context, request, &job);
        const auto t1 = std::chrono::steady_clock::now();
        mine.latency_ms.push_back(std::chrono::duration<double, std::milli>(t1 - t0).count());
        mine.codes.push_back(static_cast<int>(s.error_code()));
        if (s.ok()) {
          mine.jobs.push_back(job.name());
        } else if (mine.first_error.empty()) {
          mine.first_error = Describe(s);
        }
      }
    });
  }
  const CpuSample before = SampleCpu(server.pid());
  const auto start = std::chrono::steady_clock::now();
  phase.start = WallNow();
  go.arrive_and_wait();
  for (auto& t : threads) t.join();
  phase.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  phase.cpu = CpuBetween(before, SampleCpu(server.pid()));
  for (auto& r : results) {
    phase.latency_ms.insert(phase.latency_ms.end(), r.latency_ms.begin(), r.latency_ms.end());
    for (int code : r.codes) ++phase.codes[code];
    phase.jobs.insert(phase.jobs.end(), r.jobs.begin(), r.jobs.end());
    if (phase.first_error.empty()) phase.first_error = r.first_error;
  }
  return phase;
}

void AddSubmitRow(Table& table, const std::string& label, int clients, SubmitPhase& phase) {
  const int calls = static_cast<int>(phase.latency_ms.size());
  const int ok = phase.codes[0];
  const int exhausted = phase.codes[static_cast<int>(grpc::StatusCode::RESOURCE_EXHAUSTED)];
  const double mean = Mean(phase.latency_ms);
  const double p50 = Percentile(phase.latency_ms, 0.5);
  const double p90 = Percentile(phase.latency_ms, 0.9);
  const double p99 = Percentile(phase.latency_ms, 0.99);
  const double max = phase.latency_ms.empty() ? 0 : phase.latency_ms.back();
  table.AddRow({label, std::to_string(clients), Count(calls), Count(ok), Count(exhausted),
                Count(calls - ok - exhausted), Fixed(mean, 2), Fixed(p50, 2), Fixed(p90, 2),
                Fixed(p99, 2), Fixed(max, 2), Count(calls / phase.seconds), CpuCell(phase.cpu)});
}

// Waits until no job is queued or running, then reports how fast the tiny
// jobs ran: from the start of the phase that submitted them until then.
std::string Drain(Stub& control, const SubmitPhase& phase, absl::Duration timeout) {
  const absl::Time deadline = absl::Now() + timeout;
  for (;;) {
    auto active = AnyActive(control);
    if (!active.ok()) return std::string(active.status().message());
    if (!*active) break;
    if (absl::Now() > deadline) return "the queue did not drain in time";
    absl::SleepFor(kPollInterval);
  }
  const double seconds = WallNow() - phase.start;
  std::map<std::string, int> states;
  for (const auto& name : phase.jobs) {
    auto job = GetJob(control, name);
    if (!job.ok()) return std::string(job.status().message());
    ++states[pb::JobState_Name(job->state())];
  }
  std::vector<std::string> parts;
  parts.reserve(states.size());
  for (const auto& [state, n] : states) parts.push_back(absl::StrCat(n, " ", state));
  return absl::StrCat(absl::StrJoin(parts, ", "), "; all ended ", Fixed(seconds, 2),
                      " s after the first submit: ", Count(phase.jobs.size() / seconds),
                      " tiny jobs/s");
}

int ScenarioSubmit(const Config& config) {
  std::printf("\n## submit: SubmitTask latency (jobs of 10 trials from scratch, skip_library)\n\n");
  pb::JobSpec tiny = OmegaSpec(1);
  tiny.set_from_scratch(true);
  tiny.set_skip_library(true);
  tiny.mutable_total_trials()->set_value(10);
  Table table({"phase", "clients", "calls", "OK", "RESOURCE_EXHAUSTED", "other errors", "mean ms",
               "p50 ms", "p90 ms", "p99 ms", "max ms", "calls/s",
               "CPU s server / bench / other (nice)"});
  std::vector<std::string> notes;
  int failures = 0;
  {
    BenchServer server(BenchServerOptions(
        config.prserver,
        Flags(config, {absl::StrCat("--workers=", config.workers), "--queue_limit=1000000"})));
    if (auto s = server.Start(); !s.ok()) {
      std::printf("cannot start prserver: %s\n", std::string(s.message()).c_str());
      return 1;
    }
    auto control = OwnStub(server);
    SubmitPhase solo = RunSubmitters(server, 1, config.solo_submits, tiny);
    AddSubmitRow(table, "1 client, queue limit 10^6", 1, solo);
    if (!solo.first_error.empty()) ++failures, notes.push_back("1 client: " + solo.first_error);
    notes.push_back("after 1 client: " + Drain(*control, solo, config.timeout));
    SubmitPhase many = RunSubmitters(server, config.clients, config.submits_per_client, tiny);
    AddSubmitRow(table, "many clients, queue limit 10^6", config.clients, many);
    if (!many.first_error.empty()) ++failures, notes.push_back("many: " + many.first_error);
    notes.push_back(absl::StrCat("after ", config.clients,
                                 " clients: ", Drain(*control, many, config.timeout)));
    notes.push_back("server of the first two phases: " +
                    policy_reuse::bench::Footprint(server.pid()));
  }
  {
    // A full queue: one worker, a limit of 1 and one long job holding it.
    BenchServer server(
        BenchServerOptions(config.prserver, Flags(config, {"--workers=1", "--queue_limit=1"})));
    if (auto s = server.Start(); !s.ok()) {
      std::printf("cannot start prserver: %s\n", std::string(s.message()).c_str());
      return 1;
    }
    auto control = OwnStub(server);
    pb::JobSpec hog = OmegaSpec(2);
    hog.set_from_scratch(true);
    hog.set_skip_library(true);
    hog.mutable_total_trials()->set_value(1000000);
    auto job = Submit(*control, hog);
    if (!job.ok()) {
      std::printf("%s\n", std::string(job.status().message()).c_str());
      return 1;
    }
    SubmitPhase full = RunSubmitters(server, config.clients, config.submits_per_client, tiny);
    AddSubmitRow(table, "many clients, queue full (1 long job, limit 1)", config.clients, full);
    if (full.codes[static_cast<int>(grpc::StatusCode::RESOURCE_EXHAUSTED)] !=
        static_cast<int>(full.latency_ms.size())) {
      ++failures;
      notes.push_back("queue full: not every call was rejected: " + full.first_error);
    }
    CancelQuietly(*control, job->name());
    notes.push_back("server of the third phase: " + policy_reuse::bench::Footprint(server.pid()));
  }
  std::printf("%s\n", table.ToString().c_str());
  for (const auto& n : notes) std::printf("- %s\n", n.c_str());
  std::printf(
      "\nLatency is per call, measured in the client around the blocking SubmitTask call. "
      "calls/s: all calls / wall time of the phase. The submitted jobs run on the server's "
      "workers at the same time, so the first two phases include their CPU; in the third, one "
      "worker is busy with the long job.\n");
  return failures;
}

// --- jobs ---

int ScenarioJobs(const Config& config) {
  std::printf(
      "\n## jobs: the paper's parameters (K = 2000, K_s = 100, K_r = 1900, H = 100, 4 library "
      "policies), %d jobs, %d workers\n\n",
      config.paper_jobs, config.workers);
  BenchServer server(BenchServerOptions(
      config.prserver, Flags(config, {absl::StrCat("--workers=", config.workers)})));
  std::vector<std::string> library;
  auto control = StartWithLibrary(server, config, &library);
  if (control == nullptr) return 1;
  const auto spec_for = [&](int i) {
    pb::JobSpec spec = OmegaSpec(500 + i);
    spec.mutable_total_trials()->set_value(2000);
    spec.mutable_selection_trials()->set_value(100);
    spec.mutable_horizon()->set_value(100);
    for (const auto& name : library) spec.add_candidate_policies(name);
    return spec;  // The learned policy joins the library, as by default.
  };
  Table table({"mode", "jobs", "wall s", "jobs/min", "s per job per worker", "mean test gain",
               "chosen policy (count)", "CPU s server / bench / other (nice)", "status"});
  int failures = 0;

  // The service.
  const CpuSample before = SampleCpu(server.pid());
  const auto start = std::chrono::steady_clock::now();
  std::vector<std::string> names;
  std::string error;
  for (int i = 0; i < config.paper_jobs; ++i) {
    auto job = Submit(*control, spec_for(i));
    if (!job.ok()) {
      error = std::string(job.status().message());
      break;
    }
    names.push_back(job->name());
  }
  auto done = WaitAllTerminal(*control, names, absl::Now() + config.timeout, kPollInterval);
  const double client_wall =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  const CpuUse cpu = CpuBetween(before, SampleCpu(server.pid()));
  if (!done.ok()) {
    error = std::string(done.status().message());
    for (const auto& n : names) CancelQuietly(*control, n);
  }
  if (done.ok() && !names.empty()) {
    std::vector<double> gain;
    std::map<std::string, int> chosen;
    int succeeded = 0;
    for (const auto& job : *done) {
      if (job.state() == pb::JOB_STATE_SUCCEEDED) ++succeeded;
      gain.push_back(job.result().test_gain());
      ++chosen[job.result().chosen_policy().substr(job.result().chosen_policy().rfind('/') + 1)];
    }
    if (succeeded != static_cast<int>(done->size())) {
      error = absl::StrCat(succeeded, " of ", done->size(), " jobs SUCCEEDED");
    }
    std::vector<std::string> parts;
    parts.reserve(chosen.size());
    for (const auto& [name, n] : chosen) parts.push_back(absl::StrCat(name, " ", n));
    const double jobs = static_cast<double>(done->size());
    table.AddRow({absl::StrCat("prserver --workers=", config.workers), Count(jobs),
                  Fixed(client_wall, 2), Count(jobs / client_wall * 60),
                  Fixed(client_wall * config.workers / jobs, 3), Fixed(Mean(gain), 3),
                  absl::StrJoin(parts, ", "), CpuCell(cpu), error.empty() ? "ok" : error});
  } else {
    table.AddRow({"prserver", "-", "-", "-", "-", "-", "-", CpuCell(cpu), error});
  }
  failures += error.empty() ? 0 : 1;

  // The same runs in this process, with no service: the ceiling.
  {
    const auto& tables = PastPolicies(config.converge_trials_per_alpha);
    std::vector<CoreRun> runs(config.paper_jobs);
    const CpuSample core_before = SampleCpu(server.pid());
    const auto core_start = std::chrono::steady_clock::now();
    std::vector<std::thread> threads;
    threads.reserve(config.workers);
    for (int t = 0; t < config.workers; ++t) {
      threads.emplace_back([&, t] {
        for (int i = t; i < config.paper_jobs; i += config.workers) {
          runs[i] = RunInProcess(spec_for(i), &tables);
        }
      });
    }
    for (auto& t : threads) t.join();
    const double wall =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - core_start).count();
    const CpuUse core_cpu = CpuBetween(core_before, SampleCpu(server.pid()));
    std::vector<double> gain;
    std::map<std::string, int> chosen;
    for (const auto& r : runs) {
      gain.push_back(r.test_gain);
      ++chosen[absl::StrCat("omega", r.chosen + 1)];
    }
    std::vector<std::string> parts;
    parts.reserve(chosen.size());
    for (const auto& [name, n] : chosen) parts.push_back(absl::StrCat(name, " ", n));
    table.AddRow({absl::StrCat("in-process core, ", config.workers, " threads"),
                  Count(config.paper_jobs), Fixed(wall, 2), Count(config.paper_jobs / wall * 60),
                  Fixed(wall * config.workers / config.paper_jobs, 3), Fixed(Mean(gain), 3),
                  absl::StrJoin(parts, ", "), CpuCell(core_cpu), "ok"});
  }
  std::printf("%s", table.ToString().c_str());
  std::printf(
      "\nwall: from the first SubmitTask (all are sent at once, one after another) to the "
      "first GetJob poll (every %s) that saw the last job ended. s per job per worker: wall x "
      "workers / jobs; a job is selection, reuse, the 1000-trial greedy test and storing the "
      "learned policy. The in-process row runs the same seeds through RunPolicyReuse and "
      "TestGreedy on as many threads, with no events, no SQLite and no gRPC. Server: %s.\n",
      absl::FormatDuration(kPollInterval).c_str(),
      policy_reuse::bench::Footprint(server.pid()).c_str());
  return failures;
}

std::string CpuModel() {
  std::ifstream in("/proc/cpuinfo");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("model name", 0) == 0) {
      const size_t colon = line.find(':');
      return colon == std::string::npos ? line : line.substr(colon + 2);
    }
  }
  return "unknown";
}

}  // namespace

// idle: N watchers of a job that waits in the queue (the one worker is
// busy with a long job): the server's threads and CPU while they wait, and
// how soon they all hear the job's end when it is cancelled.
int ScenarioIdle(const Config& config) {
  const int n = absl::GetFlag(FLAGS_quick) ? 20 : absl::GetFlag(FLAGS_idle_watchers);
  std::printf("\n## idle: %d watchers of a queued job\n\n", n);
  BenchServer server(BenchServerOptions(
      config.prserver, Flags(config, {"--workers=1", absl::StrCat("--max_watchers_per_job=", n),
                                      absl::StrCat("--max_watchers=", n)})));
  if (auto s = server.Start(); !s.ok()) {
    std::printf("cannot start prserver: %s\n", std::string(s.message()).c_str());
    return 1;
  }
  auto control = OwnStub(server);
  pb::JobSpec hog = OmegaSpec(2);
  // Runs for minutes: gamma 0 learns nothing, so trials wander for H steps.
  hog.mutable_total_trials()->set_value(1000000);
  hog.mutable_gamma()->set_value(0);
  hog.mutable_horizon()->set_value(1000);
  hog.set_skip_library(true);
  auto running = Submit(*control, hog);
  auto queued = Submit(*control, hog);
  if (!running.ok() || !queued.ok()) {
    std::printf("cannot submit: %s\n",
                std::string((running.ok() ? queued : running).status().message()).c_str());
    return 1;
  }
  absl::SleepFor(absl::Milliseconds(500));
  const int threads_before =
      static_cast<int>(policy_reuse::bench::SampleThreads(server.pid()).size());
  // 100 streams per connection, each opened and read up to its first event
  // (QUEUED), so the server has admitted it.
  std::vector<std::unique_ptr<Stub>> stubs;
  struct Open {
    grpc::ClientContext context;
    std::unique_ptr<grpc::ClientReader<pb::JobEvent>> reader;
  };
  std::vector<std::unique_ptr<Open>> watches;
  int opened = 0;
  for (int i = 0; i < n; ++i) {
    if (i % 100 == 0) stubs.push_back(OwnStub(server));
    auto w = std::make_unique<Open>();
    pb::WatchJobRequest request;
    request.set_name(queued->name());
    w->reader = stubs.back()->WatchJob(&w->context, request);
    pb::JobEvent first;
    if (w->reader->Read(&first)) ++opened;
    watches.push_back(std::move(w));
  }
  absl::SleepFor(absl::Seconds(1));
  const int threads_after =
      static_cast<int>(policy_reuse::bench::SampleThreads(server.pid()).size());
  const auto threads0 = policy_reuse::bench::SampleThreads(server.pid());
  const CpuSample before = SampleCpu(server.pid());
  absl::SleepFor(absl::Seconds(5));
  const CpuUse idle = CpuBetween(before, SampleCpu(server.pid()));
  // The server's CPU less its busy worker's: what the waiting watchers cost.
  const auto threads1 = policy_reuse::bench::SampleThreads(server.pid());
  const auto worker = policy_reuse::bench::BusiestThread(threads0, threads1, "prserver");
  const double worker_cpu = worker ? worker->on_cpu : 0;
  pb::CancelJobRequest cancel;
  cancel.set_name(queued->name());
  grpc::ClientContext cancel_context;
  SetDeadline(cancel_context, absl::Seconds(30));
  pb::Job out;
  const double cancelled_at = WallNow();
  (void)control->CancelJob(&cancel_context, cancel, &out);
  int ended_ok = 0;
  for (auto& w : watches) {
    pb::JobEvent e;
    while (w->reader->Read(&e)) {
    }
    if (w->reader->Finish().ok()) ++ended_ok;
  }
  const double all_ended_ms = (WallNow() - cancelled_at) * 1000;
  Table table({"watchers open", "server threads before / with them",
               "server CPU s in 5 s (all / less the busy worker)", "all heard the cancel after ms",
               "ended OK", "peak RSS MB"});
  table.AddRow({Count(opened), absl::StrCat(threads_before, " / ", threads_after),
                absl::StrCat(Fixed(idle.server, 2), " / ", Fixed(idle.server - worker_cpu, 2)),
                Fixed(all_ended_ms, 0), Count(ended_ok),
                Fixed(policy_reuse::bench::PeakRssMb(server.pid()), 0)});
  std::printf("%s", table.ToString().c_str());
  return opened == n && ended_ok == n ? 0 : 1;
}

int main(int argc, char** argv) {
  absl::SetProgramUsageMessage(
      "pr_bench_service: end-to-end figures of a real prserver over loopback gRPC. "
      "--quick for a smoke run; --scenarios=watch,submit,jobs.");
  absl::ParseCommandLine(argc, argv);
  const Config config = ConfigFromFlags();
  std::printf("# pr_bench_service\n\n");
  std::string command;
  for (int i = 0; i < argc; ++i) absl::StrAppend(&command, i > 0 ? " " : "", argv[i]);
  std::printf("- command: %s\n", command.c_str());
  std::printf("- machine: %u hardware threads, CPU \"%s\", load average %.2f at start\n",
              std::thread::hardware_concurrency(), CpuModel().c_str(),
              policy_reuse::bench::LoadAverage());
  std::printf("- prserver: %s\n", config.prserver.c_str());
  std::printf(
      "- trials %d, watchers %d, clients %d x %d submits (solo %d), paper jobs %d, workers %d, "
      "timeout %s per run%s\n",
      config.trials, config.watchers, config.clients, config.submits_per_client,
      config.solo_submits, config.paper_jobs, config.workers,
      absl::FormatDuration(config.timeout).c_str(), absl::GetFlag(FLAGS_quick) ? " (--quick)" : "");
  std::fflush(stdout);
  int failures = 0;
  const std::vector<std::string> scenarios =
      absl::StrSplit(absl::GetFlag(FLAGS_scenarios), ',', absl::SkipEmpty());
  for (const std::string& name : scenarios) {
    const auto start = std::chrono::steady_clock::now();
    if (name == "watch") {
      failures += ScenarioWatch(config);
    } else if (name == "lone") {
      failures += ScenarioLone(config);
    } else if (name == "submit") {
      failures += ScenarioSubmit(config);
    } else if (name == "jobs") {
      failures += ScenarioJobs(config);
    } else if (name == "idle") {
      failures += ScenarioIdle(config);
    } else {
      std::printf("unknown scenario '%s' (watch, lone, submit, jobs, idle)\n", name.c_str());
      return 2;
    }
    std::printf("\n(%s took %.1f s; load average now %.2f)\n", name.c_str(),
                std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(),
                policy_reuse::bench::LoadAverage());
    std::fflush(stdout);
  }
  if (!config.client_cgroup.empty()) {
    std::printf("- watcher threads ran in %s (cpu.shares %d)\n", ClientCgroupDir().c_str(),
                absl::GetFlag(FLAGS_client_cpu_shares));
    (void)rmdir(ClientCgroupDir().c_str());  // Empty: its threads have ended.
  }
  if (failures > 0) std::printf("\n%d run(s) had errors; see the status columns.\n", failures);
  return failures > 0 ? 1 : 0;
}
