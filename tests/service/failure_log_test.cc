// FailureLog (server/failure_log.h): a failure repeated every fraction of
// a second logs a line when it starts, one per interval with the count
// since, and one when it works again.
#include "server/failure_log.h"

#include "gmock/gmock.h"
#include "gtest/gtest.h"

namespace policy_reuse::server {
namespace {

using ::testing::HasSubstr;
using ::testing::Optional;

TEST(FailureLogTest, LogsTheStartEveryIntervalWithACountAndTheEnd) {
  FailureLog log("claim jobs", absl::Seconds(30));
  const absl::Time t0 = absl::FromUnixSeconds(1000);
  const absl::Status down = absl::UnavailableError("cannot connect to PostgreSQL at x");
  EXPECT_EQ(log.Succeeded(t0), std::nullopt) << "nothing failed: nothing to say";
  EXPECT_THAT(log.Failed(down, t0), Optional(HasSubstr("cannot claim jobs: UNAVAILABLE: "
                                                       "cannot connect to PostgreSQL at x")));
  // A third of a second apart, as idle workers with leases of 1 s try.
  int lines = 0;
  absl::Time now = t0;
  for (int i = 0; i < 100; ++i) {
    now += absl::Milliseconds(333);
    if (auto line = log.Failed(down, now)) {
      ++lines;
      EXPECT_THAT(*line, HasSubstr("still cannot claim jobs (91 more failures in 30s; failing "
                                   "for 30s)"));
    }
  }
  EXPECT_EQ(lines, 1) << "100 failures over 33 s: the first line, then one after 30 s";
  EXPECT_THAT(log.Succeeded(now + absl::Seconds(1)),
              Optional(HasSubstr("can claim jobs again, after 101 failures in 34.3s")));
  EXPECT_EQ(log.Succeeded(now + absl::Seconds(2)), std::nullopt);
  // A new outage starts a new run of lines.
  EXPECT_THAT(log.Failed(down, now + absl::Seconds(3)), Optional(HasSubstr("cannot claim jobs")));
  EXPECT_THAT(log.Succeeded(now + absl::Seconds(4)),
              Optional(HasSubstr("again, after 1 failure in 1s")));
}

}  // namespace
}  // namespace policy_reuse::server
