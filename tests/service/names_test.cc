// Unit tests of the resource-name and page-token helpers (server/names.h),
// without a server process. The cases marked "fuzz" were found by
// tests/fuzz/names_fuzz.cc and page_token_fuzz.cc.
#include "server/names.h"

#include "gtest/gtest.h"

namespace policy_reuse::server {
namespace {

TEST(JobNameTest, ParsesCanonicalNames) {
  EXPECT_EQ(*ParseJobName("name", "jobs/1"), 1);
  EXPECT_EQ(*ParseJobName("name", "jobs/1234567"), 1234567);
  EXPECT_EQ(*ParseJobName("name", JobName(999999999999999999)), 999999999999999999);
}

// fuzz: each of these used to be accepted as jobs/1 (or jobs/10), so one job
// had many names.
TEST(JobNameTest, RejectsNonCanonicalNumbers) {
  for (const char* name : {"jobs/+1", "jobs/ 1", "jobs/1 ", "jobs/0001", "jobs/01", "jobs/010",
                           "jobs/\t1", "jobs/1\n", "jobs/0", "jobs/-1", "jobs/", "jobs/1e3",
                           "jobs/0x10", "jobs/99999999999999999999", "job/1", "jobs//1"}) {
    const auto id = ParseJobName("name", name);
    EXPECT_FALSE(id.ok()) << name << " parsed as " << *id;
    if (!id.ok()) {
      EXPECT_EQ(id.status().code(), absl::StatusCode::kInvalidArgument) << name;
    }
  }
}

TEST(ResourceNameTest, RoundTrips) {
  EXPECT_EQ(*ParseDomainName("name", DomainName("office")), "office");
  EXPECT_EQ(*ParsePolicyName("name", PolicyName("omega-1")), "omega-1");
  EXPECT_FALSE(ParsePolicyName("name", "policies/Omega").ok());
  EXPECT_FALSE(ParsePolicyName("name", "domains/office").ok());
}

TEST(PageTokenTest, RoundTripsAnyKey) {
  for (const std::string& key :
       {std::string("42"), std::string("omega1"), std::string("\0\xff", 2)}) {
    const auto back = DecodePageToken("jobs", "", EncodePageToken("jobs", "", key));
    ASSERT_TRUE(back.ok()) << back.status();
    EXPECT_EQ(*back, key);
  }
  EXPECT_EQ(*DecodePageToken("jobs", "", ""), "");
  EXPECT_FALSE(DecodePageToken("jobs", "", "not a token").ok());
  EXPECT_FALSE(DecodePageToken("jobs", "", EncodePageToken("jobs", "", "x").substr(1)).ok());
  EXPECT_FALSE(DecodePageToken("domains", "", EncodePageToken("jobs", "", "x")).ok());
}

}  // namespace
}  // namespace policy_reuse::server
