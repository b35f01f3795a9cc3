// Three tiers of priority on a busy machine: calls, then jobs, then watchers.
//
// Calls first: a SubmitTask or GetJob is a person or a program waiting, and
// on a machine whose cores the jobs fill it would otherwise wait behind
// them; so the job workers run at a higher nice value (--worker_nice, 5).
// Then jobs: a job's trial rate should not depend on how many clients watch
// it; watchers that cannot keep up fall behind into the store and catch up
// when there is CPU to spare. So the threads that serve watchers (the
// streaming executor's, and gRPC's callback threads as they run a watch's
// reactions) run higher still (--stream_nice, 15). Lowering needs no
// privilege.
//
// Thread-safety: affects only the calling thread.
#ifndef POLICY_REUSE_SERVER_THREAD_PRIORITY_H_
#define POLICY_REUSE_SERVER_THREAD_PRIORITY_H_

namespace policy_reuse::server {

// Raises the calling thread's nice value to at least `nice` (0 leaves it),
// once per thread; later calls on the same thread do nothing.
void LowerThisThreadPriority(int nice);

}  // namespace policy_reuse::server

#endif  // POLICY_REUSE_SERVER_THREAD_PRIORITY_H_
