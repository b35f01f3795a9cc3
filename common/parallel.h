// Running independent work items on a few threads.
#ifndef POLICY_REUSE_COMMON_PARALLEL_H_
#define POLICY_REUSE_COMMON_PARALLEL_H_

#include <functional>

namespace policy_reuse {

// Calls body(i) for every i in [0, n), on up to `threads` threads (0 means
// one per hardware core), and returns when all are done. Items are claimed
// in index order; each must write only its own output slot, which is what
// makes results independent of the thread count.
void ParallelFor(int n, int threads, const std::function<void(int)>& body);

// The thread count that `threads` = 0 stands for.
int DefaultThreadCount();

}  // namespace policy_reuse

#endif  // POLICY_REUSE_COMMON_PARALLEL_H_
