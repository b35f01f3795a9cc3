// `prserver copy --from=DB --to=DB [--merge] [--skip_active_jobs]
// [--skip_damaged]`: the command line of store_copy.h. Each DB is a SQLite
// path or a postgresql:// URI, as prserver's --db (the password only from
// PGPASSFILE or PGPASSWORD). Prints what it copied on stdout; errors on
// stderr. Exit status 0 when the copy is complete, 1 when it failed (the
// message says what was written), 2 for a command-line error.
#ifndef POLICY_REUSE_SERVER_COPY_COMMAND_H_
#define POLICY_REUSE_SERVER_COPY_COMMAND_H_

namespace policy_reuse::server {

// `argv[0]` is "copy"; the rest are the command's flags. Its own flags, not
// prserver's: a copy serves nothing.
int RunCopyCommand(int argc, char** argv);

}  // namespace policy_reuse::server

#endif  // POLICY_REUSE_SERVER_COPY_COMMAND_H_
