// A thin RAII layer over the SQLite C API: connections, prepared statements,
// and errors as absl::Status. Nothing here knows the schema.
#ifndef POLICY_REUSE_SERVER_SQLITE_H_
#define POLICY_REUSE_SERVER_SQLITE_H_

#include <sqlite3.h>

#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <string>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"

namespace policy_reuse::server {

class Statement;

struct SqliteOptions {
  // What a committed transaction survives (SQLite's `synchronous` in WAL
  // mode):
  //   kNormal: a crash of the process, at any point; a power loss or OS
  //            crash may lose the last transactions before the WAL was
  //            synced at a checkpoint (never corrupts the file).
  //   kFull:   also a power loss or OS crash: the WAL is synced at every
  //            commit, which costs an fsync per transaction.
  enum class Synchronous { kNormal, kFull };
  Synchronous synchronous = Synchronous::kNormal;
};

class Connection {
 public:
  // Opens (creating if needed) `path` in WAL mode with foreign keys on and a
  // busy timeout, so a reader never sees `database is locked`.
  static absl::StatusOr<std::unique_ptr<Connection>> Open(const std::string& path,
                                                          const SqliteOptions& options = {});
  ~Connection();
  Connection(const Connection&) = delete;
  Connection& operator=(const Connection&) = delete;

  // Runs one or more statements that take no parameters.
  absl::Status Exec(absl::string_view sql);
  // A statement for one SQL text. Statements are kept once used (up to
  // kCachedStatements texts) and handed out again, reset, so the queries a
  // server runs over and over are compiled once; a text that is being used
  // by another Statement at the same time gets a fresh one.
  absl::StatusOr<Statement> Prepare(absl::string_view sql);
  int64_t LastInsertRowId() const;
  int Changes() const;
  sqlite3* raw() { return db_; }

 private:
  friend class Statement;
  static constexpr size_t kCachedStatements = 64;
  explicit Connection(sqlite3* db) : db_(db) {}
  // Takes back a statement that is done with; it is reset here.
  void Release(std::string sql, sqlite3_stmt* stmt);

  sqlite3* db_;
  std::map<std::string, sqlite3_stmt*, std::less<>> idle_;
};

// A prepared statement. Bind indexes count from 1; column indexes from 0.
class Statement {
 public:
  Statement(Statement&& other) noexcept
      : stmt_(other.stmt_), db_(other.db_), owner_(other.owner_), sql_(std::move(other.sql_)) {
    other.stmt_ = nullptr;
  }
  Statement& operator=(Statement&&) = delete;
  ~Statement();

  Statement& Bind(int index, int64_t value);
  Statement& Bind(int index, double value);
  Statement& Bind(int index, absl::string_view text);
  Statement& BindBlob(int index, absl::string_view bytes);
  Statement& BindNull(int index);

  // True while a row is available; false at the end.
  absl::StatusOr<bool> Step();
  // Steps a statement that returns no rows.
  absl::Status Run();
  void Reset();

  int64_t ColumnInt(int i) const;
  double ColumnDouble(int i) const;
  std::string ColumnText(int i) const;
  std::string ColumnBlob(int i) const;
  bool ColumnIsNull(int i) const;

 private:
  friend class Connection;
  Statement(sqlite3_stmt* stmt, sqlite3* db, Connection* owner, std::string sql)
      : stmt_(stmt), db_(db), owner_(owner), sql_(std::move(sql)) {}
  sqlite3_stmt* stmt_;
  sqlite3* db_;
  Connection* owner_;  // Takes the statement back when this one is done.
  std::string sql_;
};

// Maps a SQLite result code to a status; constraint violations become
// ALREADY_EXISTS or FAILED_PRECONDITION so callers can pass them on.
absl::Status SqliteError(sqlite3* db, int rc, absl::string_view what);

}  // namespace policy_reuse::server

#endif  // POLICY_REUSE_SERVER_SQLITE_H_
