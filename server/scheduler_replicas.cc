// The half of Scheduler for a store shared by replicas (scheduler.h): the
// workers that claim with ClaimNextJob, the lease heartbeat and the change
// feed.
#include <algorithm>
#include <cstdint>
#include <utility>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/time/clock.h"
#include "server/log.h"
#include "server/names.h"
#include "server/scheduler.h"
#include "server/thread_priority.h"

namespace policy_reuse::server {
namespace {

// How long the feed waits for a notification before it checks for
// shutdown (the most a stop waits for it) and, now and then, looks at the
// streams it follows in the store anyway.
constexpr absl::Duration kFeedWait = absl::Milliseconds(250);

// How often a cancel of a job running on another replica looks whether the
// job has ended, and for how long.
constexpr absl::Duration kRemoteEndPoll = absl::Milliseconds(20);
constexpr absl::Duration kRemoteEndWait = absl::Seconds(10);

}  // namespace

void Scheduler::SharedWorkerLoop() {
  LowerThisThreadPriority(options_.worker_nice);
  const absl::Duration idle_look = HeartbeatInterval(options_.lease);
  for (;;) {
    uint64_t seen = 0;
    {
      absl::MutexLock lock(&mu_);
      if (stop_.load()) return;
      seen = work_signal_;
    }
    auto claimed = store_.ClaimNextJob(owner_);
    // While the database is down every idle worker fails here every
    // idle_look: the log gets the start, a line now and then, and the end.
    if (!claimed.ok()) {
      if (auto line = claim_errors_.Failed(claimed.status(), absl::Now())) LogError(*line);
    } else if (auto line = claim_errors_.Succeeded(absl::Now())) {
      LogInfo(*line);
    }
    if (!claimed.ok() || !claimed->has_value()) {
      // Nothing to claim: wait for a sign of work, or look again later for
      // leases that expire meanwhile.
      absl::MutexLock lock(&mu_);
      const auto woken = [this, seen]() ABSL_SHARED_LOCKS_REQUIRED(mu_) {
        return stop_.load() || work_signal_ != seen;
      };
      mu_.AwaitWithTimeout(absl::Condition(&woken), idle_look);
      continue;
    }
    Store::ClaimedJob job = **std::move(claimed);
    auto id = ParseJobName("name", job.job.name());
    if (!id.ok()) continue;
    const JobLease lease = job.lease;
    auto control = std::make_shared<JobControl>();
    control->stop = &stop_;
    {
      absl::MutexLock lock(&mu_);
      // A run of an older generation here (its lease lost) is stale: its
      // entry gives way.
      Running& running = running_[*id];
      running.control = control;
      running.lease = lease;
      running.renewed = absl::Now();
    }
    RunJob(store_, streams_, tables_, std::move(job), *control, options_.runner);
    {
      // Another worker here may have reclaimed the job after this run lost
      // its lease: that run's entry stays.
      absl::MutexLock lock(&mu_);
      if (auto it = running_.find(*id);
          it != running_.end() && it->second.lease.generation == lease.generation) {
        running_.erase(it);
      }
    }
    if (stop_.load() && !control->lease_lost.load()) {
      // Left RUNNING at shutdown: let another replica resume it now rather
      // than after the lease. ABORTED: it ended after all.
      const absl::Status released = store_.ReleaseLease(*id, lease);
      if (!released.ok() && !absl::IsAborted(released)) {
        LogWarning(absl::StrCat(JobName(*id), ": cannot release its lease (", released.message(),
                                "); another replica resumes it when the lease expires"));
      }
    }
  }
}

void Scheduler::HeartbeatLoop() {
  const absl::Duration every = HeartbeatInterval(options_.lease);
  for (;;) {
    std::vector<std::pair<int64_t, Running>> leases;
    {
      absl::MutexLock lock(&mu_);
      mu_.AwaitWithTimeout(absl::Condition(&workers_done_), every);
      if (workers_done_) return;
      for (const auto& [id, running] : running_) {
        if (!running.lease.owner.empty()) leases.emplace_back(id, running);
      }
    }
    for (const auto& [id, running] : leases) {
      JobControl& control = *running.control;
      if (control.lease_lost.load()) continue;
      auto renewed = store_.RenewLease(id, running.lease);
      if (renewed.ok()) {
        if (*renewed) control.cancel = true;
        absl::MutexLock lock(&mu_);
        if (auto it = running_.find(id);
            it != running_.end() && it->second.lease.generation == running.lease.generation) {
          it->second.renewed = absl::Now();
        }
        continue;
      }
      if (absl::IsAborted(renewed.status())) {
        control.lease_lost = true;
        LogWarning(absl::StrCat(JobName(id), ": lost its lease (", renewed.status().message(),
                                "); its run here stops without writing"));
      } else if (absl::Now() - running.renewed >= options_.lease) {
        // Another replica may reclaim it any moment: stop writing first.
        control.lease_lost = true;
        LogError(absl::StrCat(JobName(id), ": its lease could not be renewed for ",
                              absl::FormatDuration(options_.lease), " (",
                              renewed.status().ToString(),
                              "); its run here stops, and a replica that reaches the database "
                              "resumes it from its checkpoint"));
      } else {
        LogWarning(absl::StrCat(JobName(id), ": renewing its lease failed (",
                                renewed.status().message(), "); trying again"));
      }
    }
  }
}

bool Scheduler::RunsHere(int64_t job_id) {
  auto it = running_.find(job_id);
  return it != running_.end() && !it->second.control->lease_lost.load();
}

void Scheduler::Apply(const JobChange& change, bool* wake) {
  if (change.state == pb::JOB_STATE_QUEUED) *wake = true;
  {
    absl::MutexLock lock(&mu_);
    if (RunsHere(change.job_id)) {
      if (change.cancel_requested) running_[change.job_id].control->cancel = true;
      // This replica's own run publishes its stream; a change by anyone
      // else means the run here is stale, and the stream follows the store.
      if (change.owner == owner_) return;
    }
  }
  if (IsTerminal(change.state)) {
    streams_.Finish(change.job_id, change.last_sequence);
  } else if (auto stream = streams_.Find(change.job_id); stream != nullptr) {
    stream->Advance(change.last_sequence);
  }
}

void Scheduler::SweepRemoteStreams() {
  for (const int64_t id : streams_.JobIds()) {
    {
      absl::MutexLock lock(&mu_);
      if (RunsHere(id)) continue;
    }
    auto job = store_.GetJob(id);
    auto last = store_.LastSequence(id);
    if (!last.ok()) continue;
    if (absl::IsNotFound(job.status()) || (job.ok() && IsTerminal(job->state()))) {
      streams_.Finish(id, *last);
    } else if (auto stream = streams_.Find(id); stream != nullptr) {
      stream->Advance(*last);
    }
  }
}

void Scheduler::FeedLoop() {
  // An idle feed reads the streams it follows from the store this often,
  // for a notification lost without its session breaking.
  const absl::Duration sweep_every = HeartbeatInterval(options_.lease);
  absl::Time last_sweep = absl::InfinitePast();
  bool reachable = true;
  while (!stop_.load()) {
    bool missed = false;
    auto changes = store_.AwaitJobChanges(kFeedWait, &missed);
    if (!changes.ok()) {
      if (reachable) {
        LogWarning(absl::StrCat("not hearing of job changes from other replicas: ",
                                changes.status().message(), "; trying again"));
      }
      reachable = false;
      continue;
    }
    if (!reachable) LogInfo("hearing of job changes from other replicas again");
    reachable = true;
    bool wake = missed;
    for (const JobChange& change : *changes) Apply(change, &wake);
    if (missed || (changes->empty() && absl::Now() - last_sweep >= sweep_every)) {
      SweepRemoteStreams();
      last_sweep = absl::Now();
    }
    if (wake) {
      absl::MutexLock lock(&mu_);
      ++work_signal_;
    }
  }
}

absl::StatusOr<int> Scheduler::ActiveInStore() {
  // One statement: two reads (the queued ids, then the running ones)
  // counted a job claimed between them twice. A job storing its end is
  // still RUNNING in the store until that commits, and no client can have
  // seen it end before, so nothing here plays JobControl::ending's part.
  auto active = store_.CountActiveJobs();
  if (!active.ok()) return active.status();
  return static_cast<int>(std::min<int64_t>(*active, INT32_MAX));
}

void Scheduler::AwaitRemoteEnd(int64_t job_id) {
  const absl::Time deadline = absl::Now() + kRemoteEndWait;
  while (absl::Now() < deadline) {
    auto job = store_.GetJob(job_id);
    if (!job.ok() || IsTerminal(job->state())) return;
    absl::SleepFor(kRemoteEndPoll);
  }
}

}  // namespace policy_reuse::server
