#include "server/scheduler.h"

#include <algorithm>
#include <utility>

#include "absl/strings/str_cat.h"
#include "server/events.h"
#include "server/log.h"
#include "server/names.h"

namespace policy_reuse::server {
absl::Status Scheduler::Start() {
  auto interrupted = store_.JobIdsInState(pb::RUNNING);
  if (!interrupted.ok()) return interrupted.status();
  for (const int64_t id : *interrupted) {
    auto job = store_.GetJob(id);
    if (!job.ok()) return job.status();
    job->set_state(pb::QUEUED);
    job->set_restarts(job->restarts() + 1);
    if (auto s = store_.UpdateJob(*job, {}); !s.ok()) return s;
    LogInfo(absl::StrCat(job->name(), " was interrupted; re-queued to resume (restart ",
                         job->restarts(), ")"));
  }
  auto queued = store_.JobIdsInState(pb::QUEUED);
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

absl::StatusOr<pb::Job> Scheduler::Submit(const pb::JobSpec& spec, const std::string& request_id) {
  {
    // Reserve a place, so concurrent submissions insert into the store in
    // parallel rather than one at a time under the lock.
    absl::MutexLock lock(&mu_);
    if (stop_.load()) return absl::UnavailableError("the server is shutting down");
    const int active = static_cast<int>(queue_.size() + running_.size()) + reserved_;
    if (active >= options_.queue_limit) {
      return absl::ResourceExhaustedError(absl::StrCat("the job queue is full: ", active,
                                                       " jobs are queued or running (limit ",
                                                       options_.queue_limit, "); retry later"));
    }
    ++reserved_;
  }
  pb::Job job;
  job.set_state(pb::QUEUED);
  *job.mutable_spec() = spec;
  job.mutable_progress()->set_trials_total(spec.total_trials().value());
  *job.mutable_create_time() = Now();
  pb::JobEvent first = StateEvent(pb::QUEUED, "submitted");
  first.set_sequence(1);
  bool existed = false;
  auto id = store_.InsertJob(job, first, request_id, &existed);
  {
    absl::MutexLock lock(&mu_);
    --reserved_;
    if (id.ok() && !existed) queue_.push_back(*id);
  }
  if (!id.ok()) return id.status();
  if (existed) return store_.GetJob(*id);
  // The job as stored, QUEUED: a worker may already have picked it up.
  job.set_name(JobName(*id));
  job.set_last_sequence(1);
  return job;
}

absl::StatusOr<pb::Job> Scheduler::Cancel(int64_t job_id) {
  {
    absl::MutexLock lock(&mu_);
    auto job = store_.GetJob(job_id);
    if (!job.ok()) return job.status();
    if (IsTerminal(job->state())) {
      return absl::FailedPreconditionError(
          absl::StrCat(job->name(), " has already ended as ", pb::JobState_Name(job->state())));
    }
    auto queued = std::find(queue_.begin(), queue_.end(), job_id);
    if (queued != queue_.end()) {
      queue_.erase(queued);
      job->set_state(pb::CANCELLED);
      *job->mutable_end_time() = Now();
      pb::JobEvent e = StateEvent(pb::CANCELLED, "cancelled by request while queued");
      e.set_job(job->name());
      e.set_sequence(job->last_sequence() + 1);
      job->set_last_sequence(e.sequence());
      if (auto s = store_.UpdateJob(*job, {e}); !s.ok()) return s;
      return *job;
    }
    auto running = running_.find(job_id);
    if (running == running_.end()) {
      return absl::FailedPreconditionError(absl::StrCat(job->name(), " is not queued or running"));
    }
    running->second->cancel = true;
    // Cancellation is checked between trials, so the job ends almost at once.
    const auto ended = [this, job_id]()
                           ABSL_SHARED_LOCKS_REQUIRED(mu_) { return running_.count(job_id) == 0; };
    mu_.AwaitWithTimeout(absl::Condition(&ended), absl::Seconds(10));
  }
  return store_.GetJob(job_id);
}

void Scheduler::WorkerLoop() {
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
      running_[id] = control;
    }
    RunJob(store_, streams_, id, *control);
    absl::MutexLock lock(&mu_);
    running_.erase(id);
  }
}

void Scheduler::Shutdown() {
  {
    absl::MutexLock lock(&mu_);
    stop_ = true;
  }
  for (std::thread& w : workers_) {
    if (w.joinable()) w.join();
  }
  workers_.clear();
}

}  // namespace policy_reuse::server
