// The decoded-table cache: found by version, least recently used out first,
// and through LoadPolicyTable on a real SQLite store never serving a table
// the store no longer holds.
#include "server/policy_table_cache.h"

#include <memory>
#include <string>

#include "common/policy_codec.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "server/store.h"
#include "server/stored_inputs.h"
#include "tests/support/temp_dir.h"

namespace policy_reuse::server {
namespace {

using ::testing::HasSubstr;

// A table of `states` states whose every value is `value`.
std::shared_ptr<const QTable> Table(int states, double value) {
  return std::make_shared<const QTable>(states, value);
}

PolicyVersion Version(const std::string& id, uint32_t checksum, int64_t seconds = 1) {
  return PolicyVersion{id, checksum, seconds, 0};
}

TEST(PolicyTableCacheTest, FindsATableOnlyByItsWholeVersion) {
  PolicyTableCache cache(1 << 20);
  auto a = Table(4, 1.0);
  cache.Insert(Version("a", 7), a);
  EXPECT_EQ(cache.Find(Version("a", 7)), a);
  EXPECT_EQ(cache.Find(Version("a", 8)), nullptr);     // Another checksum.
  EXPECT_EQ(cache.Find(Version("a", 7, 2)), nullptr);  // Created again.
  EXPECT_EQ(cache.Find(Version("b", 7)), nullptr);
  // A new version of the id replaces the old one.
  auto a2 = Table(4, 2.0);
  cache.Insert(Version("a", 8), a2);
  EXPECT_EQ(cache.Find(Version("a", 8)), a2);
  EXPECT_EQ(cache.Find(Version("a", 7)), nullptr);
  EXPECT_EQ(cache.size(), 1);
  EXPECT_EQ(cache.bytes(), PolicyTableCache::BytesOf(*a2));
}

TEST(PolicyTableCacheTest, DropsTheLeastRecentlyUsedPastItsCapacity) {
  const int64_t one = PolicyTableCache::BytesOf(QTable(100));
  PolicyTableCache cache(2 * one);
  auto a = Table(100, 1.0);
  cache.Insert(Version("a", 1), a);
  cache.Insert(Version("b", 1), Table(100, 2.0));
  ASSERT_NE(cache.Find(Version("a", 1)), nullptr);  // b is now the least recent.
  cache.Insert(Version("c", 1), Table(100, 3.0));
  EXPECT_NE(cache.Find(Version("a", 1)), nullptr);
  EXPECT_EQ(cache.Find(Version("b", 1)), nullptr);
  EXPECT_NE(cache.Find(Version("c", 1)), nullptr);
  EXPECT_EQ(cache.bytes(), 2 * one);
  // Larger than the whole capacity: not kept, and nothing else dropped for it.
  cache.Insert(Version("big", 1), Table(300, 4.0));
  EXPECT_EQ(cache.Find(Version("big", 1)), nullptr);
  EXPECT_EQ(cache.size(), 2);
  // A table a job holds outlives its entry.
  cache.Insert(Version("d", 1), Table(100, 5.0));
  cache.Insert(Version("e", 1), Table(100, 6.0));
  EXPECT_EQ(cache.Find(Version("a", 1)), nullptr);
  EXPECT_EQ(a->at(99, 3), 1.0);
}

TEST(PolicyTableCacheTest, CapacityZeroKeepsNothing) {
  PolicyTableCache cache(0);
  cache.Insert(Version("a", 1), Table(4, 1.0));
  EXPECT_EQ(cache.Find(Version("a", 1)), nullptr);
  EXPECT_EQ(cache.size(), 0);
}

class LoadPolicyTableTest : public ::testing::Test {
 protected:
  void SetUp() override {
    auto store = Store::Open(dir_.path() + "/library.db");
    ASSERT_TRUE(store.ok()) << store.status();
    store_ = *std::move(store);
  }

  void Import(const std::string& id, double value, int64_t created_seconds) {
    pb::Policy policy;
    policy.set_name("policies/" + id);
    policy.set_domain("domains/office");
    policy.mutable_create_time()->set_seconds(created_seconds);
    ASSERT_TRUE(store_->InsertPolicy(policy, EncodeQTableBinary(QTable(16, value))).ok());
  }

  testing::TempDir dir_;
  std::unique_ptr<Store> store_;
  PolicyTableCache cache_{1 << 20};
};

TEST_F(LoadPolicyTableTest, ReadsOnceAndServesTheSameTableAfter) {
  Import("p", 0.5, 100);
  auto first = LoadPolicyTable(*store_, cache_, "policies/p", "candidate");
  ASSERT_TRUE(first.ok()) << first.status();
  EXPECT_EQ((*first)->at(15, 3), 0.5);
  EXPECT_EQ(cache_.size(), 1);
  auto second = LoadPolicyTable(*store_, cache_, "policies/p", "candidate");
  ASSERT_TRUE(second.ok()) << second.status();
  EXPECT_EQ(second->get(), first->get());
}

TEST_F(LoadPolicyTableTest, NeverServesAPolicyDeletedOrReplacedSince) {
  Import("p", 0.5, 100);
  ASSERT_TRUE(LoadPolicyTable(*store_, cache_, "policies/p", "candidate").ok());
  ASSERT_TRUE(store_->DeletePolicy("p").ok());
  auto gone = LoadPolicyTable(*store_, cache_, "policies/p", "candidate");
  ASSERT_FALSE(gone.ok());
  EXPECT_EQ(gone.status().code(), absl::StatusCode::kNotFound);
  EXPECT_THAT(std::string(gone.status().message()), HasSubstr("candidate policies/p: "));
  // The same id imported again with another table.
  Import("p", 0.25, 200);
  auto replaced = LoadPolicyTable(*store_, cache_, "policies/p", "candidate");
  ASSERT_TRUE(replaced.ok()) << replaced.status();
  EXPECT_EQ((*replaced)->at(15, 3), 0.25);
}

}  // namespace
}  // namespace policy_reuse::server
