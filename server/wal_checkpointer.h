// Copies a SQLite database's write-ahead log back into the database file on
// a thread of its own.
//
// SQLite checkpoints automatically inside the commit that takes the log past
// 1000 pages: that commit reads the log back, writes the pages into the
// database and syncs it. The committing thread is a job's, storing a batch
// of its events, so a lone job of a million trials spent about a third of
// its I/O system calls, and every fdatasync, on checkpoints. With this, the
// writer's automatic checkpoints are off; its commits only note the log's
// size (a hook, a few instructions), and this thread checkpoints once the
// log holds `pages` pages.
//
// Checkpoints are PASSIVE: they never block the writer or readers, and copy
// what no reader still needs. The log is rewound only by a write that finds
// all of it copied, which a checkpoint racing a steady stream of commits
// seldom leaves behind; so when the log reaches kHardLimitFactor times
// `pages`, the commit that finds it so checkpoints itself, as SQLite would
// have, copying just what this thread has not (and the next write rewinds
// the log). Durability is unchanged: a commit is durable in the log as
// before (synchronous=NORMAL or FULL), and a checkpoint syncs the database
// before the log is reused.
//
// Thread-safety: the hook runs on the writer's thread, under the store's
// write lock; everything else is internal.
#ifndef POLICY_REUSE_SERVER_WAL_CHECKPOINTER_H_
#define POLICY_REUSE_SERVER_WAL_CHECKPOINTER_H_

#include <memory>
#include <string>
#include <thread>

#include "absl/base/thread_annotations.h"
#include "absl/status/statusor.h"
#include "absl/synchronization/mutex.h"
#include "server/sqlite.h"

namespace policy_reuse::server {

class WalCheckpointer {
 public:
  // Four times SQLite's own threshold (SQLITE_DEFAULT_WAL_AUTOCHECKPOINT):
  // a checkpoint copies each page once however often it was written since
  // the one before, and the pages every job writes (the jobs table's and
  // its indexes') are copied once per 4000 log pages instead of per 1000.
  // Paper jobs per minute +1.4 / +4.8 / +5.8 % in three alternated runs of
  // 1000 (docs/performance.md); the log grows to 16 MiB (4 KiB pages), 64
  // at its bound, and the file is cut back to 16 MiB when the log rewinds.
  static constexpr int kDefaultPages = 4000;
  // The log's bound, in multiples of `pages`.
  static constexpr int kHardLimitFactor = 4;

  // Opens a connection of its own to `path`, installs the hook on `writer`
  // (which replaces its automatic checkpoints) and starts the thread.
  // `writer` must outlive the hook: close it before destroying this.
  static absl::StatusOr<std::unique_ptr<WalCheckpointer>> Start(const std::string& path,
                                                                Connection& writer,
                                                                const SqliteOptions& options,
                                                                int pages = kDefaultPages);
  // Stops the thread after the checkpoint under way, if any.
  ~WalCheckpointer();
  WalCheckpointer(const WalCheckpointer&) = delete;
  WalCheckpointer& operator=(const WalCheckpointer&) = delete;

  // Checkpoints run so far by this thread, and by commits that found the
  // log at its bound (for tests).
  int64_t checkpoints() const;
  int64_t writer_checkpoints() const;

 private:
  WalCheckpointer(std::unique_ptr<Connection> conn, int pages)
      : conn_(std::move(conn)), pages_(pages) {}
  // sqlite3_wal_hook's callback: after each commit, with the log's size.
  static int OnCommit(void* self, sqlite3* db, const char* name, int log_pages);
  void Loop();

  const std::unique_ptr<Connection> conn_;  // Used by the thread only.
  const int pages_;
  mutable absl::Mutex mu_;
  bool due_ ABSL_GUARDED_BY(mu_) = false;
  bool stopping_ ABSL_GUARDED_BY(mu_) = false;
  int64_t checkpoints_ ABSL_GUARDED_BY(mu_) = 0;
  int64_t writer_checkpoints_ ABSL_GUARDED_BY(mu_) = 0;
  std::thread thread_;
};

}  // namespace policy_reuse::server

#endif  // POLICY_REUSE_SERVER_WAL_CHECKPOINTER_H_
