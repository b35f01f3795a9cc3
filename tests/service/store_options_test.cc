// The store's options, tested in-process against a real SQLite file:
// durability maps to SQLite's synchronous setting, and the reader pool is
// bounded.
#include <unistd.h>

#include <filesystem>
#include <thread>

#include "gtest/gtest.h"
#include "server/sqlite.h"
#include "server/store.h"
#include "tests/service/server_process.h"

namespace policy_reuse::testing {
namespace {

using server::Connection;
using server::SqliteOptions;
using server::Store;
using server::StoreOptions;

int64_t Synchronous(Connection& db) {
  auto stmt = db.Prepare("PRAGMA synchronous");
  EXPECT_TRUE(stmt.ok());
  auto row = stmt->Step();
  EXPECT_TRUE(row.ok() && *row);
  return stmt->ColumnInt(0);
}

TEST(SqliteOptionsTest, DurabilitySetsSynchronous) {
  TempDir dir;
  auto normal = Connection::Open(dir.path() + "/a.db");
  ASSERT_TRUE(normal.ok());
  EXPECT_EQ(Synchronous(**normal), 1);  // NORMAL
  SqliteOptions full;
  full.synchronous = SqliteOptions::Synchronous::kFull;
  auto strict = Connection::Open(dir.path() + "/a.db", full);
  ASSERT_TRUE(strict.ok());
  EXPECT_EQ(Synchronous(**strict), 2);  // FULL
}

// File descriptors of this process open on `path`: one per connection.
int OpenDescriptorsOn(const std::string& path) {
  int n = 0;
  const auto target = std::filesystem::canonical(path);
  for (const auto& entry : std::filesystem::directory_iterator("/proc/self/fd")) {
    std::error_code ec;
    const auto link = std::filesystem::read_symlink(entry.path(), ec);
    if (!ec && link == target) ++n;
  }
  return n;
}

TEST(StoreReadersTest, ReaderPoolIsBounded) {
  TempDir dir;
  const std::string path = dir.path() + "/library.db";
  StoreOptions options;
  options.max_readers = 2;
  auto store = Store::Open(path, options);
  ASSERT_TRUE(store.ok()) << store.status().message();
  std::vector<std::thread> threads;
  std::atomic<int> failures{0};
  for (int t = 0; t < 16; ++t) {
    threads.emplace_back([&] {
      for (int i = 0; i < 200; ++i) {
        if (!(*store)->GetDomain("office").ok()) ++failures;
      }
    });
  }
  for (auto& t : threads) t.join();
  EXPECT_EQ(failures.load(), 0);
  // The lock, the writer, the log's checkpointer and the readers.
  EXPECT_LE(OpenDescriptorsOn(path), 3 + options.max_readers);
}

}  // namespace
}  // namespace policy_reuse::testing
