// The pieces of server/auth.h that decide, before any call, whether the
// server may start: which addresses count as reachable only from this
// machine, and how tokens are read.
#include "server/auth.h"

#include <cstdlib>
#include <fstream>

#include "gtest/gtest.h"
#include "tests/service/server_process.h"

namespace policy_reuse::testing {
namespace {

using server::IsLoopbackAddress;
using server::LoadTokens;

TEST(LoopbackTest, OnlyLocalAddressesAreLoopback) {
  for (const char* local : {"127.0.0.1:50051", "127.1.2.3:0", "localhost:50051", "[::1]:50051",
                            "unix:/tmp/prserver.sock", "ipv4:127.0.0.1:1"}) {
    EXPECT_TRUE(IsLoopbackAddress(local)) << local;
  }
  for (const char* reachable : {"0.0.0.0:50051", "[::]:50051", "10.0.0.7:50051",
                                "example.com:50051", "127.example.com:50051", ":50051"}) {
    EXPECT_FALSE(IsLoopbackAddress(reachable)) << reachable;
  }
}

TEST(LoadTokensTest, MergesFlagEnvironmentAndFile) {
  TempDir dir;
  const std::string file = dir.path() + "/tokens";
  std::ofstream(file) << "# comment\n  from-file  \n\nsecond-from-file\n";
  auto tokens = LoadTokens("from-flag", file, "env-a, env-b,");
  ASSERT_TRUE(tokens.ok()) << tokens.status().message();
  EXPECT_EQ(*tokens, (std::vector<std::string>{"from-flag", "env-a", "env-b", "from-file",
                                               "second-from-file"}));
  auto none = LoadTokens("", "", "");
  ASSERT_TRUE(none.ok());
  EXPECT_TRUE(none->empty());
}

TEST(LoadTokensTest, RefusesWhatCannotBeAToken) {
  TempDir dir;
  EXPECT_FALSE(LoadTokens("", dir.path() + "/missing", "").ok());
  EXPECT_FALSE(LoadTokens("two words", "", "").ok());
  const std::string empty = dir.path() + "/empty";
  std::ofstream(empty) << "# only a comment\n";
  EXPECT_FALSE(LoadTokens("", empty, "").ok());
}

}  // namespace
}  // namespace policy_reuse::testing
