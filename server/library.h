// The policy library as the API defines it: domains and the policies learned
// on them, validated and kept in the store.
//
// Each method takes its RPC's request message and returns the response
// message, or a status whose message names the field at fault (echoing a
// bounded prefix of a bad value): INVALID_ARGUMENT for a malformed request,
// NOT_FOUND / ALREADY_EXISTS / FAILED_PRECONDITION as the store decides,
// RESOURCE_EXHAUSTED past a limit, DATA_LOSS for a damaged stored table. The
// RPC handlers only map that status (service.cc).
//
// Thread safety: every method may be called concurrently; the store
// serializes writes.
#ifndef POLICY_REUSE_SERVER_LIBRARY_H_
#define POLICY_REUSE_SERVER_LIBRARY_H_

#include <atomic>
#include <cstdint>
#include <memory>

#include "absl/functional/function_ref.h"
#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "policyreuse/v1/policy_reuse.pb.h"
#include "server/paging.h"
#include "server/policy_upload.h"
#include "server/store.h"
#include "server/validation.h"

namespace policy_reuse::server {

// GetPolicy's FULL view carries at most this many Q values (a 256x256 map);
// larger tables are for ExportPolicy, which streams.
inline constexpr int kDefaultMaxInlineValues = 262144;

struct LibraryOptions {
  int max_inline_values = kDefaultMaxInlineValues;
  // The server's --max_message_bytes. ExportPolicy's chunks, list pages and
  // the FULL view stay below it.
  int max_message_bytes = kDefaultMaxMessageBytes;
  // The server's --max_import_bytes: the most Q table bytes one ImportPolicy
  // stream may send.
  int64_t max_import_bytes = kDefaultMaxImportBytes;
  // The server's --max_concurrent_imports: ImportPolicy streams at once.
  int max_concurrent_imports = kDefaultMaxConcurrentImports;
  // The server's --max_goals, for a policy's task and a list filter's.
  int max_goals = kDefaultMaxGoals;
};

class Library {
 public:
  // `store` is not owned and must outlive the library.
  Library(Store& store, LibraryOptions options) : store_(store), options_(options) {}

  // --- Domains ---
  absl::StatusOr<pb::Domain> CreateDomain(const pb::CreateDomainRequest& request);
  absl::StatusOr<pb::Domain> GetDomain(const pb::GetDomainRequest& request);
  absl::StatusOr<pb::ListDomainsResponse> ListDomains(const pb::ListDomainsRequest& request);
  absl::Status DeleteDomain(const pb::DeleteDomainRequest& request);

  // --- Policies ---

  // One ImportPolicy stream, from its first message to its end. It holds one
  // of the max_concurrent_imports places while it lives, and buffers at most
  // max_import_bytes of table.
  class Import {
   public:
    // Takes the stream's next message; its `data` is moved out.
    absl::Status Add(pb::ImportPolicyRequest& message) { return upload_.Add(message); }

   private:
    friend class Library;
    Import(std::atomic<int>& open, const LibraryOptions& options)
        : slot_(open, options.max_concurrent_imports), upload_(options.max_import_bytes) {}
    UploadSlot slot_;
    PolicyUpload upload_;
  };
  // RESOURCE_EXHAUSTED, naming the flag, when max_concurrent_imports
  // streams are open.
  absl::StatusOr<std::unique_ptr<Import>> BeginImport();
  // After the stream's last message: checks the policy against its domain,
  // measures its gain with a seeded greedy test (so the same table always
  // measures the same gain) and stores it.
  absl::StatusOr<pb::Policy> FinishImport(Import& import);

  absl::StatusOr<pb::Policy> GetPolicy(const pb::GetPolicyRequest& request);
  absl::StatusOr<pb::ListPoliciesResponse> ListPolicies(const pb::ListPoliciesRequest& request);
  absl::Status DeletePolicy(const pb::DeletePolicyRequest& request);
  // Passes ExportPolicy's messages to `write` in order: the metadata with the
  // first, then the table's bytes in chunks below max_message_bytes.
  // CANCELLED when `write` returns false (the client went away).
  absl::Status ExportPolicy(const pb::ExportPolicyRequest& request,
                            absl::FunctionRef<bool(const pb::ExportPolicyResponse&)> write);

 private:
  Store& store_;
  const LibraryOptions options_;
  std::atomic<int> open_imports_{0};
};

}  // namespace policy_reuse::server

#endif  // POLICY_REUSE_SERVER_LIBRARY_H_
