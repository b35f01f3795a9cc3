#include "tests/postgres/private_cluster.h"

#include <cstdlib>
#include <fstream>
#include <utility>

#include "absl/strings/str_cat.h"

namespace policy_reuse::testing {

PrivateCluster::PrivateCluster(std::string state_dir) : state_dir_(std::move(state_dir)) {}

PrivateCluster::~PrivateCluster() { Run("stop"); }

absl::Status PrivateCluster::Start() {
  if (const int status = Run("start"); status != 0) {
    return absl::InternalError(
        absl::StrCat("pg_cluster.sh start ", state_dir_, " returned ", status));
  }
  std::ifstream in(state_dir_ + "/uri");
  std::string uri;
  if (!std::getline(in, uri)) {
    return absl::InternalError(absl::StrCat("no URI in ", state_dir_, "/uri"));
  }
  setenv("PGPASSFILE", (state_dir_ + "/pgpass").c_str(), 1);
  uri_ = std::move(uri);
  return absl::OkStatus();
}

int PrivateCluster::Run(const std::string& command) {
  const std::string line =
      "bash " PR_PG_CLUSTER_SCRIPT " " + command + " " + state_dir_ + " >/dev/null";
  return std::system(line.c_str());
}

}  // namespace policy_reuse::testing
