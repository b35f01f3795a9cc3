// A PostgreSQL cluster of one test's own, for the tests that restart or
// crash the database under running servers: the shared cluster of the test
// run (pg_cluster.sh, started by a CTest fixture) serves other tests at the
// same time and must stay up.
//
// The object owns the cluster: Start() runs `pg_cluster.sh start` on
// `state_dir`, and the destructor runs `pg_cluster.sh stop` (which stops the
// server and removes its data), whether or not Start() succeeded. The state
// folder is the caller's and must outlive the object; the servers a test
// starts on the cluster should be stopped before it goes.
//
// Start() also points PGPASSFILE, for this process and the servers it
// starts from then on, at this cluster's password file: the shared
// cluster's is no longer used.
//
// Not thread-safe: one thread starts, drives and destroys it.
#ifndef POLICY_REUSE_TESTS_POSTGRES_PRIVATE_CLUSTER_H_
#define POLICY_REUSE_TESTS_POSTGRES_PRIVATE_CLUSTER_H_

#include <string>

#include "absl/status/status.h"

namespace policy_reuse::testing {

class PrivateCluster {
 public:
  explicit PrivateCluster(std::string state_dir);
  ~PrivateCluster();
  PrivateCluster(const PrivateCluster&) = delete;
  PrivateCluster& operator=(const PrivateCluster&) = delete;

  // Starts the cluster and reads its base URI
  // (postgresql://prtest@127.0.0.1:PORT). An error when pg_cluster.sh fails
  // or writes no URI. Call once.
  absl::Status Start();

  // Runs `pg_cluster.sh command state_dir` ("restart", "down", "up", ...;
  // see pg_cluster.sh) and returns its std::system status: 0 on success.
  int Run(const std::string& command);

  // The base URI; empty before a successful Start().
  const std::string& uri() const { return uri_; }

 private:
  const std::string state_dir_;
  std::string uri_;
};

}  // namespace policy_reuse::testing

#endif  // POLICY_REUSE_TESTS_POSTGRES_PRIVATE_CLUSTER_H_
