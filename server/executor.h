// A small, fixed pool of threads that runs posted tasks in order.
//
// The streaming side of the server does its blocking work here (reading
// events back from the store, waking watchers), so that neither the job that
// publishes events nor gRPC's callback threads ever wait on SQLite, and the
// number of threads stays fixed however many clients watch.
//
// Thread-safety: Post may be called from any thread, also from a task.
// Ownership: the destructor runs the tasks already posted, then joins.
#ifndef POLICY_REUSE_SERVER_EXECUTOR_H_
#define POLICY_REUSE_SERVER_EXECUTOR_H_

#include <deque>
#include <functional>
#include <thread>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/synchronization/mutex.h"

namespace policy_reuse::server {

class Executor {
 public:
  explicit Executor(int threads);
  ~Executor();
  Executor(const Executor&) = delete;
  Executor& operator=(const Executor&) = delete;

  void Post(std::function<void()> task);

 private:
  void Loop();

  absl::Mutex mu_;
  std::deque<std::function<void()>> tasks_ ABSL_GUARDED_BY(mu_);
  bool stopping_ ABSL_GUARDED_BY(mu_) = false;
  std::vector<std::thread> threads_;
};

}  // namespace policy_reuse::server

#endif  // POLICY_REUSE_SERVER_EXECUTOR_H_
