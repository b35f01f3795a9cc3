#include "server/wal_checkpointer.h"

#include <utility>

#include "absl/strings/str_cat.h"
#include "server/log.h"

namespace policy_reuse::server {

absl::StatusOr<std::unique_ptr<WalCheckpointer>> WalCheckpointer::Start(
    const std::string& path, Connection& writer, const SqliteOptions& options, int pages) {
  auto conn = Connection::Open(path, options);
  if (!conn.ok()) return conn.status();
  // When a commit rewinds the log, it truncates the file to this (SQLite
  // otherwise keeps its largest size for good): a burst past the bound, a
  // long transaction or readers holding old snapshots leave no lasting
  // file of up to kHardLimitFactor times the threshold. Pages of 4 KiB, the
  // default size.
  if (auto s = writer.Exec(absl::StrCat("PRAGMA journal_size_limit = ", int64_t{pages} * 4096));
      !s.ok()) {
    return s;
  }
  auto checkpointer =
      std::unique_ptr<WalCheckpointer>(new WalCheckpointer(*std::move(conn), pages));
  sqlite3_wal_hook(writer.raw(), &WalCheckpointer::OnCommit, checkpointer.get());
  checkpointer->thread_ = std::thread([c = checkpointer.get()] { c->Loop(); });
  return checkpointer;
}

WalCheckpointer::~WalCheckpointer() {
  {
    absl::MutexLock lock(&mu_);
    stopping_ = true;
  }
  thread_.join();
}

int64_t WalCheckpointer::checkpoints() const {
  absl::MutexLock lock(&mu_);
  return checkpoints_;
}

int64_t WalCheckpointer::writer_checkpoints() const {
  absl::MutexLock lock(&mu_);
  return writer_checkpoints_;
}

int WalCheckpointer::OnCommit(void* self, sqlite3* db, const char* /*name*/, int log_pages) {
  auto* c = static_cast<WalCheckpointer*>(self);
  if (log_pages < c->pages_) return SQLITE_OK;
  if (log_pages >= c->pages_ * kHardLimitFactor) {
    // What SQLite's automatic checkpoint does; its errors are not the
    // commit's (which is done), and the next commit tries again.
    (void)sqlite3_wal_checkpoint_v2(db, nullptr, SQLITE_CHECKPOINT_PASSIVE, nullptr, nullptr);
    absl::MutexLock lock(&c->mu_);
    ++c->writer_checkpoints_;
    return SQLITE_OK;
  }
  absl::MutexLock lock(&c->mu_);
  c->due_ = true;
  return SQLITE_OK;
}

void WalCheckpointer::Loop() {
  for (;;) {
    {
      absl::MutexLock lock(&mu_);
      const auto ready = [this]() ABSL_SHARED_LOCKS_REQUIRED(mu_) { return due_ || stopping_; };
      mu_.Await(absl::Condition(&ready));
      if (stopping_) return;
      due_ = false;
    }
    int log_pages = 0, copied = 0;
    const int rc = sqlite3_wal_checkpoint_v2(conn_->raw(), nullptr, SQLITE_CHECKPOINT_PASSIVE,
                                             &log_pages, &copied);
    // BUSY: another checkpoint is running (a person's sqlite3 shell, say);
    // the next commit past the threshold asks again.
    if (rc != SQLITE_OK && rc != SQLITE_BUSY) {
      LogWarning(absl::StrCat("checkpointing the database's log: ",
                              SqliteError(conn_->raw(), rc, "checkpoint").message()));
    }
    absl::MutexLock lock(&mu_);
    ++checkpoints_;
  }
}

}  // namespace policy_reuse::server
