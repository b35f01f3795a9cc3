#include "server/scheduler.h"

#include <unistd.h>

#include <algorithm>
#include <optional>
#include <utility>

#include "absl/random/random.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "server/events.h"
#include "server/log.h"
#include "server/names.h"
#include "server/thread_priority.h"

namespace policy_reuse::server {
namespace {

// "host:pid:random": unique per process, readable in a job row.
std::string MakeOwnerId() {
  char host[256] = {};
  if (gethostname(host, sizeof(host) - 1) != 0) host[0] = '\0';
  absl::BitGen gen;
  return absl::StrFormat("%s:%d:%08x", host, getpid(), absl::Uniform<uint32_t>(gen));
}

}  // namespace

Scheduler::Scheduler(Store& store, StreamRegistry& streams, SchedulerOptions options)
    : store_(store),
      streams_(streams),
      options_(options),
      owner_(MakeOwnerId()),
      tables_(options_.runner.policy_cache_bytes) {}

absl::Status Scheduler::Start() {
  if (store_.shared()) {
    // Jobs left RUNNING are other replicas' (or a dead one's, reclaimed
    // when their lease expires); no queue is kept here.
    LogInfo(absl::StrCat("sharing the database with any other replicas as ", owner_, "; leases of ",
                         absl::FormatDuration(options_.lease)));
    for (int i = 0; i < std::max(1, options_.workers); ++i) {
      workers_.emplace_back([this] { SharedWorkerLoop(); });
    }
    heartbeat_ = std::thread([this] { HeartbeatLoop(); });
    feed_ = std::thread([this] { FeedLoop(); });
    return absl::OkStatus();
  }
  auto interrupted = store_.InterruptRunningJobs();
  if (!interrupted.ok()) return interrupted.status();
  for (const int64_t id : *interrupted) {
    LogInfo(absl::StrCat(JobName(id), " was interrupted; re-queued to resume"));
  }
  auto queued = store_.JobIdsInState(pb::JOB_STATE_QUEUED);
  if (!queued.ok()) return queued.status();
  {
    absl::MutexLock lock(&mu_);
    queue_.assign(queued->begin(), queued->end());
  }
  for (int i = 0; i < std::max(1, options_.workers); ++i) {
    workers_.emplace_back([this] { WorkerLoop(); });
  }
  return absl::OkStatus();
}

absl::StatusOr<pb::Job> Scheduler::Submit(const pb::JobSpec& spec, const std::string& request_id,
                                          const std::string& request_fingerprint,
                                          const std::vector<std::string>& warnings) {
  // Replicas: every replica's jobs count, as the store has them.
  std::optional<int> in_store;
  if (store_.shared()) {
    auto active = ActiveInStore();
    if (!active.ok()) return active.status();
    in_store = *active;
  }
  {
    // Reserve a place, so concurrent submissions insert into the store in
    // parallel rather than one at a time under the lock.
    absl::MutexLock lock(&mu_);
    if (stop_.load()) return absl::UnavailableError("the server is shutting down");
    int running = 0;
    for (const auto& [id, job] : running_) running += job.control->ending.load() ? 0 : 1;
    const int active = in_store.value_or(static_cast<int>(queue_.size()) + running) + reserved_;
    if (active >= options_.queue_limit) {
      return absl::ResourceExhaustedError(absl::StrCat("the job queue is full: ", active,
                                                       " jobs are queued or running (limit ",
                                                       options_.queue_limit, "); retry later"));
    }
    ++reserved_;
  }
  Store::NewJob new_job;
  new_job.job.set_state(pb::JOB_STATE_QUEUED);
  *new_job.job.mutable_spec() = spec;
  new_job.job.mutable_progress()->set_trials_total(spec.total_trials().value());
  *new_job.job.mutable_create_time() = Now();
  for (const std::string& w : warnings) new_job.job.add_warnings(w);
  new_job.first_event = StateEvent(
      pb::JOB_STATE_QUEUED,
      warnings.empty() ? "submitted" : absl::StrCat("submitted; ", absl::StrJoin(warnings, "; ")));
  new_job.first_event.set_sequence(1);
  new_job.request_id = request_id;
  new_job.request_fingerprint = request_fingerprint;
  bool existed = false;
  auto job = store_.InsertJob(std::move(new_job), &existed);
  absl::MutexLock lock(&mu_);
  --reserved_;
  if (!job.ok()) return job.status();
  if (!existed && store_.shared()) {
    ++work_signal_;  // A worker here may claim it before any notification.
  } else if (!existed) {
    auto id = ParseJobName("name", job->name());
    if (id.ok()) queue_.push_back(*id);
  }
  // The job as stored when it was accepted: a worker may already run it.
  return job;
}

absl::StatusOr<pb::Job> Scheduler::Cancel(int64_t job_id) {
  // A queued job ends at once. The claim and this cancel are both
  // conditional on QUEUED, so exactly one of them wins a race.
  auto cancelled = store_.CancelQueuedJob(job_id);
  if (cancelled.ok()) {
    // Its watchers wait on its stream for it to start: it has ended.
    streams_.Finish(job_id, cancelled->last_sequence());
    absl::MutexLock lock(&mu_);
    queue_.erase(std::remove(queue_.begin(), queue_.end(), job_id), queue_.end());
    return cancelled;
  }
  if (!absl::IsFailedPrecondition(cancelled.status())) return cancelled.status();
  if (absl::Status s = store_.RequestCancel(job_id); !s.ok()) {
    auto job = store_.GetJob(job_id);
    if (!job.ok()) return job.status();
    if (IsTerminal(job->state())) {
      return absl::FailedPreconditionError(
          absl::StrCat(job->name(), " has already ended as ", pb::JobState_Name(job->state())));
    }
    return s;
  }
  // The request is stored, so the job can no longer end otherwise; tell its
  // worker at once, and give it a moment to end.
  bool here = false;
  {
    absl::MutexLock lock(&mu_);
    if (auto running = running_.find(job_id); running != running_.end()) {
      here = true;
      running->second.control->cancel = true;
      const auto ended = [this, job_id]() ABSL_SHARED_LOCKS_REQUIRED(mu_) {
        return running_.count(job_id) == 0;
      };
      mu_.AwaitWithTimeout(absl::Condition(&ended), absl::Seconds(10));
    }
  }
  // Running on another replica, which hears of the request through the
  // change feed (or at its next write or renewal).
  if (!here && store_.shared()) AwaitRemoteEnd(job_id);
  return store_.GetJob(job_id);
}

void Scheduler::WorkerLoop() {
  LowerThisThreadPriority(options_.worker_nice);
  for (;;) {
    int64_t id = 0;
    std::shared_ptr<JobControl> control;
    {
      absl::MutexLock lock(&mu_);
      const auto ready = [this]() ABSL_SHARED_LOCKS_REQUIRED(mu_) {
        return stop_.load() || !queue_.empty();
      };
      mu_.Await(absl::Condition(&ready));
      if (stop_.load()) return;
      id = queue_.front();
      queue_.pop_front();
      control = std::make_shared<JobControl>();
      control->stop = &stop_;
      Running& running = running_[id];
      running.control = control;
      running.renewed = absl::Now();
    }
    auto claimed = store_.ClaimJob(id, owner_);
    bool retry = false;
    if (claimed.ok()) {
      RunJob(store_, streams_, tables_, *std::move(claimed), *control, options_.runner);
    } else if (absl::IsFailedPrecondition(claimed.status()) || absl::IsDataLoss(claimed.status()) ||
               absl::IsNotFound(claimed.status())) {
      // Cancelled or deleted between queue and claim, or marked damaged:
      // nothing to run. Watchers waiting for it to start read its end.
      streams_.Finish(id, 0);
    } else {
      // The store could not be written (busy, full): try again shortly.
      LogError(absl::StrCat(JobName(id), ": cannot claim: ", claimed.status().ToString()));
      retry = true;
    }
    absl::MutexLock lock(&mu_);
    running_.erase(id);
    if (retry) {
      mu_.AwaitWithTimeout(absl::Condition(&stop_flag_), absl::Milliseconds(200));
      if (!stop_.load()) queue_.push_front(id);
    }
  }
}

void Scheduler::Shutdown() {
  {
    absl::MutexLock lock(&mu_);
    stop_ = true;
    stop_flag_ = true;
  }
  for (std::thread& w : workers_) {
    if (w.joinable()) w.join();
  }
  workers_.clear();
  {
    // The heartbeat renews the leases of the runs stopping until they are
    // all done.
    absl::MutexLock lock(&mu_);
    workers_done_ = true;
  }
  if (heartbeat_.joinable()) heartbeat_.join();
  if (feed_.joinable()) feed_.join();
}

}  // namespace policy_reuse::server
