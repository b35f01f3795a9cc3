// The log checkpointer on a real SQLite file: commits leave the
// checkpointing to its thread, and the log is copied back and rewound.
#include "server/wal_checkpointer.h"

#include <filesystem>
#include <memory>
#include <string>

#include "absl/time/clock.h"
#include "gtest/gtest.h"
#include "server/sqlite.h"
#include "tests/support/temp_dir.h"

namespace policy_reuse::server {
namespace {

// Waits up to 10 s for `checkpointer` to have run more than `after` times.
bool CheckpointedSince(const WalCheckpointer& checkpointer, int64_t after) {
  const absl::Time deadline = absl::Now() + absl::Seconds(10);
  while (checkpointer.checkpoints() <= after && absl::Now() < deadline) {
    absl::SleepFor(absl::Milliseconds(5));
  }
  return checkpointer.checkpoints() > after;
}

// Commits `rows` rows of 4000 bytes (a page each) in one transaction.
void CommitRows(Connection& writer, int rows) {
  const std::string blob(4000, 'x');
  ASSERT_TRUE(writer.Exec("BEGIN IMMEDIATE").ok());
  for (int row = 0; row < rows; ++row) {
    auto insert = writer.Prepare("INSERT INTO t(data) VALUES(?)");
    ASSERT_TRUE(insert.ok()) << insert.status();
    ASSERT_TRUE(insert->BindBlob(1, blob).Run().ok());
  }
  ASSERT_TRUE(writer.Exec("COMMIT").ok());
}

TEST(WalCheckpointerTest, CopiesTheLogBackAndKeepsItBounded) {
  testing::TempDir dir;
  const std::string path = dir.path() + "/wal.db";
  auto writer = Connection::Open(path);
  ASSERT_TRUE(writer.ok()) << writer.status();
  auto checkpointer = WalCheckpointer::Start(path, **writer, {}, /*pages=*/256);
  ASSERT_TRUE(checkpointer.ok()) << checkpointer.status();
  ASSERT_TRUE((*writer)->Exec("CREATE TABLE t(id INTEGER PRIMARY KEY, data BLOB)").ok());
  constexpr int kRounds = 8;  // Of 2 MB each, 16 MB in all.
  for (int round = 0; round < kRounds; ++round) {
    const int64_t before = (*checkpointer)->checkpoints();
    for (int i = 0; i < 5; ++i) ASSERT_NO_FATAL_FAILURE(CommitRows(**writer, 100));
    // 500 pages and more: past the threshold, so the thread checkpoints.
    ASSERT_TRUE(CheckpointedSince(**checkpointer, before)) << "round " << round;
  }
  // The rows reached the database file (all but what the latest commits
  // left in the log), and the log was rewound rather than holding all 16 MB.
  EXPECT_GE(std::filesystem::file_size(path), 10u << 20);
  // (A commit at the bound finds the thread's checkpoint under way now and
  // then, and waits for a later commit: the log may pass the bound by what
  // is written meanwhile, here up to 9 MB.)
  EXPECT_LT(std::filesystem::file_size(path + "-wal"), 12u << 20);
  writer->reset();
  checkpointer->reset();
  auto reader = Connection::Open(path);
  ASSERT_TRUE(reader.ok());
  auto count = (*reader)->Prepare("SELECT count(*) FROM t");
  ASSERT_TRUE(count.ok());
  ASSERT_TRUE(*count->Step());
  EXPECT_EQ(count->ColumnInt(0), kRounds * 500);
}

TEST(WalCheckpointerTest, AfterABurstTheLogFileShrinksBackToTheThreshold) {
  testing::TempDir dir;
  const std::string path = dir.path() + "/wal.db";
  auto writer = Connection::Open(path);
  ASSERT_TRUE(writer.ok()) << writer.status();
  constexpr int kPages = 256;  // 1 MiB of 4 KiB pages.
  auto checkpointer = WalCheckpointer::Start(path, **writer, {}, kPages);
  ASSERT_TRUE(checkpointer.ok()) << checkpointer.status();
  ASSERT_TRUE((*writer)->Exec("CREATE TABLE t(id INTEGER PRIMARY KEY, data BLOB)").ok());
  // One transaction of 8 MB: nothing can be copied back before it commits,
  // so the log grows past its bound.
  ASSERT_NO_FATAL_FAILURE(CommitRows(**writer, 2000));
  EXPECT_GE(std::filesystem::file_size(path + "-wal"), 7u << 20);
  // That commit found the log at its bound and copied it back; the next
  // ones rewind the log and cut the file.
  for (int i = 0; i < 3; ++i) {
    ASSERT_TRUE((*writer)->Exec("INSERT INTO t(data) VALUES(x'00')").ok());
  }
  EXPECT_LE(std::filesystem::file_size(path + "-wal"), uint64_t{kPages} * 4096);
  EXPECT_GE((*checkpointer)->writer_checkpoints(), 1);
}

}  // namespace
}  // namespace policy_reuse::server
