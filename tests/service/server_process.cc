#include "tests/service/server_process.h"

#include <sys/wait.h>

#include <cstdlib>

#include "absl/time/time.h"
#include "gtest/gtest.h"

namespace policy_reuse::testing {
namespace {

// deploy/sanitize.sh sets PR_TEST_STOP_SERVER=graceful: then every server
// is stopped with SIGTERM at the end of its test, so that LeakSanitizer's
// exit-time check runs in it too and a report there fails the test.
bool StopGracefullyAtEnd() {
  const char* how = std::getenv("PR_TEST_STOP_SERVER");
  return how != nullptr && std::string(how) == "graceful";
}

}  // namespace

ServerProcess::~ServerProcess() {
  if (auto status = process_.EndedByItself()) {
    ADD_FAILURE() << "prserver " << DescribeWaitStatus(*status) << " before the test ended";
    return;
  }
  if (!process_.running() || !StopGracefullyAtEnd()) return;  // ~PrserverProcess kills it.
  process_.DropChannel();
  const int status = process_.Stop(absl::Seconds(60));
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0)
      << "prserver " << DescribeWaitStatus(status) << " on SIGTERM at the end of the test";
}

void ServerProcess::Start() {
  const absl::Status started = process_.Start();
  ASSERT_TRUE(started.ok()) << started;
}

}  // namespace policy_reuse::testing
