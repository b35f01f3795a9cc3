// A real Store for the fuzz targets that need one: a SQLite file in a
// fresh temporary directory with the built-in office domain, a small second
// domain, and a few policies on each, so that candidate checks (unknown,
// repeated, of another domain) are all reachable.
#ifndef POLICY_REUSE_TESTS_FUZZ_FUZZ_STORE_H_
#define POLICY_REUSE_TESTS_FUZZ_FUZZ_STORE_H_

#include "server/store.h"

namespace policy_reuse::fuzzing {

// Opened once per process and never closed (a fuzz target runs until it
// exits or is killed); its directory is removed at exit.
server::Store& FuzzStore();

}  // namespace policy_reuse::fuzzing

#endif  // POLICY_REUSE_TESTS_FUZZ_FUZZ_STORE_H_
