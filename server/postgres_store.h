// The PostgreSQL backend of the store contract (store.h), for a library
// and a queue that outgrow one machine. Uses libpqxx (Debian's libpqxx-dev
// 6.4), the C++ client of libpq.
//
// The database: a libpq URI, postgresql://user@host:port/dbname (or
// postgres://). The password comes only from PGPASSFILE (~/.pgpass) or
// PGPASSWORD, which libpq reads itself; a URI that holds one is refused, as
// every local user can read a command line. Open adds what the URI does not
// say: connect_timeout (StoreOptions.postgres), TCP keepalives, and
// application_name "prserver host:pid" (how pg_stat_activity shows each
// replica).
//
// Transactions, on a pool of at most StoreOptions.postgres.max_connections
// connections (one per transaction while it runs):
//   - The transitions of one job (claim, progress, finish, cancel, request
//     cancel, delete) are READ COMMITTED transactions that first lock the
//     job's row (SELECT ... FOR UPDATE); every transaction that changes a
//     job's rows holds that lock, so they are serialized per job and jobs
//     never wait on each other. ClaimNextJob takes the oldest QUEUED row
//     with FOR UPDATE SKIP LOCKED: claimers never wait on each other and
//     never get the same job.
//   - Library changes and submissions (domains, policies, InsertJob, the
//     start-up recovery) are SERIALIZABLE: policy-id reservations, candidates
//     and deletes see one order, as under SQLite's single writer.
// A serialization failure or deadlock reported by PostgreSQL runs the
// transaction again (with a short random backoff), as does a connection
// found broken before COMMIT (a database restart: the pool reconnects);
// a caller sees UNAVAILABLE only when that keeps failing for
// PostgresOptions.retry_window (--pg_retry_seconds, 10 s). A connection lost
// during COMMIT is UNAVAILABLE at once (the write may or may not have been
// committed) unless the method can tell by reading back, which the job
// transitions do.
//
// Replicas: any number of prservers may share one database (shared() is
// true; see store.h, Leases). A claim or a renewal sets the lease's expiry,
// lease_expires = now() + StoreOptions.lease on the database's clock;
// ClaimNextJob's SKIP LOCKED query takes a RUNNING row whose lease expired
// as it takes a QUEUED one, interrupting and claiming it in one
// transaction. Every transaction that changes a job ends with a
// pg_notify on the channel prserver_job_changes (NOTIFY is scoped to the
// database) whose payload is "id state cancel_requested last_sequence
// owner", delivered at COMMIT in commit order; AwaitJobChanges LISTENs on a
// session of its own, outside the pool, made again when it breaks. A session
// idle inside a transaction for a lease (at least 1 s) is ended by
// PostgreSQL (idle_in_transaction_session_timeout), so that a replica frozen
// mid-transaction cannot keep a job's row lock, and so the job, past its
// lease.
//
// Schema: table schema_version (one row), migrated up to
// kPostgresSchemaVersion at Open, each migration one transaction. A database
// with a newer version, or with prserver's tables but no schema_version, is
// refused (FAILED_PRECONDITION). Every text key that pages are ordered by is
// COLLATE "C", so pages come in byte order as in SQLite.
#ifndef POLICY_REUSE_SERVER_POSTGRES_STORE_H_
#define POLICY_REUSE_SERVER_POSTGRES_STORE_H_

#include <memory>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "server/store.h"

namespace policy_reuse::server {

inline constexpr int kPostgresSchemaVersion = 2;

// Store::Open for a PostgreSQL URI.
absl::StatusOr<std::unique_ptr<Store>> OpenPostgresStore(const std::string& uri,
                                                         const StoreOptions& options = {});

// The URI as messages show it: postgresql://user@host:port/dbname, without
// any password or options. INVALID_ARGUMENT when libpq cannot parse it or it
// holds a password.
absl::StatusOr<std::string> PostgresDisplayName(const std::string& uri);

// The other prservers with a session on the database, by application_name
// ("prserver host:pid"), in order: every replica holds one from its start
// (its LISTEN session), idle or not, so `prserver copy`, which must not run
// beside them, can tell (one whose URI sets another application_name
// cannot be told). Sessions of this process are left out. Sessions of
// other roles are seen only when this role may see them (the same role, or
// pg_read_all_stats). UNAVAILABLE when the database cannot be reached.
absl::StatusOr<std::vector<std::string>> OtherPrserversOnDatabase(const std::string& uri);

}  // namespace policy_reuse::server

#endif  // POLICY_REUSE_SERVER_POSTGRES_STORE_H_
