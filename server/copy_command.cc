#include "server/copy_command.h"

#include <sys/stat.h>

#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <utility>

#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "absl/strings/strip.h"
#include "server/postgres_store.h"
#include "server/store.h"
#include "server/store_copy.h"

namespace policy_reuse::server {

namespace {

constexpr char kUsage[] =
    "usage: prserver copy --from=DB --to=DB [--merge] [--skip_active_jobs] [--skip_damaged]\n"
    "                     [--force]\n"
    "\n"
    "Copies a library from one database to another: its domains, its policies (checksums\n"
    "verified) and its ended jobs with their events, under the same names. DB is a SQLite\n"
    "file or a PostgreSQL URI postgresql://user@host:port/dbname (the password from\n"
    "PGPASSFILE or PGPASSWORD). No prserver may run on either database: a SQLite file's\n"
    "server is refused by its lock, PostgreSQL replicas by their sessions on the database\n"
    "(pg_stat_activity); the source is opened as prserver would open it (an older schema\n"
    "is migrated).\n"
    "\n"
    "  --merge             the destination may hold data: identical items are skipped, an\n"
    "                      item that differs fails the copy (without it, the destination\n"
    "                      must be empty)\n"
    "  --skip_active_jobs  leave queued and running jobs behind instead of failing\n"
    "  --skip_damaged      leave damaged rows of the source behind instead of failing\n"
    "  --force             copy even with prserver replicas on a PostgreSQL database (their\n"
    "                      writes during the copy may be missed or half copied)\n"
    "\n"
    "Nothing is written when a problem is found first (every problem is named). See\n"
    "server/store_copy.h.\n";

int Usage(const std::string& message) {
  std::fprintf(stderr, "prserver copy: %s (prserver copy --help)\n", message.c_str());
  return 2;
}

int Fail(const std::string& message) {
  std::fprintf(stderr, "prserver copy: %s\n", message.c_str());
  return 1;
}

// How messages show a database: a URI without password or options.
std::string Display(const std::string& db) {
  if (!IsPostgresUri(db)) return db;
  auto display = PostgresDisplayName(db);
  return display.ok() ? *display : "the PostgreSQL database";
}

// The store's messages name prserver's flag (--db ...); here it is `flag`.
std::string AboutFlag(const char* flag, absl::string_view message) {
  if (absl::ConsumePrefix(&message, "--db ")) return absl::StrCat(flag, " ", message);
  return absl::StrCat(flag, ": ", message);
}

bool SameSqliteFile(const std::string& a, const std::string& b) {
  std::error_code ec;
  return a == b || std::filesystem::equivalent(a, b, ec);
}

}  // namespace

int RunCopyCommand(int argc, char** argv) {
  std::string from;
  std::string to;
  CopyOptions options;
  bool force = false;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg == "--help" || arg == "-h") {
      std::fputs(kUsage, stdout);
      return 0;
    }
    if (absl::StartsWith(arg, "--from=")) {
      from = arg.substr(7);
    } else if (absl::StartsWith(arg, "--to=")) {
      to = arg.substr(5);
    } else if (arg == "--merge") {
      options.merge = true;
    } else if (arg == "--skip_active_jobs") {
      options.skip_active_jobs = true;
    } else if (arg == "--skip_damaged") {
      options.skip_damaged = true;
    } else if (arg == "--force") {
      force = true;
    } else {
      return Usage(absl::StrCat("unknown argument '", arg.substr(0, 64), "'"));
    }
  }
  if (from.empty() || to.empty()) return Usage("--from and --to are both needed");
  for (const auto& [flag, db] : {std::pair{"--from", from}, std::pair{"--to", to}}) {
    if (IsPostgresUri(db)) {
      if (auto display = PostgresDisplayName(db); !display.ok()) {
        return Usage(AboutFlag(flag, display.status().message()));
      }
    }
  }
  if (IsPostgresUri(from) == IsPostgresUri(to) &&
      (IsPostgresUri(from) ? Display(from) == Display(to) : SameSqliteFile(from, to))) {
    return Usage(absl::StrCat("--from and --to are the same database, ", Display(from)));
  }
  // Replicas share a PostgreSQL database by design, so nothing there keeps
  // them out as SQLite's lock does; their sessions show them.
  for (const auto& [flag, db] : {std::pair{"--from", from}, std::pair{"--to", to}}) {
    if (!IsPostgresUri(db)) continue;
    auto others = OtherPrserversOnDatabase(db);
    if (!others.ok()) return Fail(AboutFlag(flag, others.status().message()));
    if (others->empty() || force) continue;
    return Fail(absl::StrCat(
        flag, ": ", Display(db), " is in use by ", others->size(), " prserver",
        others->size() == 1 ? "" : "s", " (", absl::StrJoin(*others, ", "),
        "): stop them first, as a copy moves a library at rest (--force copies anyway)"));
  }
  // Opening a SQLite path creates the file: a mistyped source would copy
  // an empty library.
  if (!IsPostgresUri(from) && !std::filesystem::is_regular_file(from)) {
    return Fail(absl::StrCat("--from: there is no SQLite database at ", from));
  }
  // As prserver: the destination's files are this user's only.
  umask(077);
  if (!IsPostgresUri(to)) {
    if (const std::filesystem::path parent = std::filesystem::path(to).parent_path();
        !parent.empty()) {
      std::error_code ec;
      std::filesystem::create_directories(parent, ec);
    }
  }
  auto source = Store::Open(from);
  if (!source.ok()) {
    return Fail(absl::StrCat(AboutFlag("--from", source.status().message()),
                             absl::IsFailedPrecondition(source.status())
                                 ? " (stop that prserver first: a copy moves a library at rest)"
                                 : ""));
  }
  auto destination = Store::Open(to);
  if (!destination.ok()) return Fail(AboutFlag("--to", destination.status().message()));

  auto report = CopyStore(**source, **destination, options);
  if (!report.ok()) {
    return Fail(
        absl::StrCat("from ", Display(from), " to ", Display(to), ": ", report.status().message()));
  }
  const auto counts = [](const CopyReport::Count& c, const char* what) {
    return c.identical == 0
               ? absl::StrCat(c.copied, " ", what)
               : absl::StrCat(c.copied, " ", what, " (", c.identical, " already there, identical)");
  };
  std::printf("prserver copy: %s to %s: copied %s, %s, %s with %lld event rows\n",
              Display(from).c_str(), Display(to).c_str(),
              counts(report->domains, "domains").c_str(),
              counts(report->policies, "policies").c_str(), counts(report->jobs, "jobs").c_str(),
              static_cast<long long>(report->event_rows));
  for (const std::string& left : report->left_behind) {
    std::printf("prserver copy: left behind: %s\n", left.c_str());
  }
  return 0;
}

}  // namespace policy_reuse::server
