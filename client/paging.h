// Walking the pages of a List RPC.
#ifndef POLICY_REUSE_CLIENT_PAGING_H_
#define POLICY_REUSE_CLIENT_PAGING_H_

#include <grpcpp/support/status.h>

#include <CLI/CLI.hpp>
#include <string>
#include <vector>

namespace prclient {

// The paging flags every list command has.
struct PageFlags {
  int page_size = 0;  // 0: the server's default.
  std::string page_token;
  bool all = false;

  void Register(CLI::App& command) {
    command.add_option("--page-size", page_size, "Items per page (server default 50, max 1000)")
        ->check(CLI::NonNegativeNumber);
    command.add_option("--page-token", page_token,
                       "Start at this page (the nextPageToken of a previous JSON listing)");
    command.add_flag("-A,--all", all, "Follow next_page_token to list every item");
  }
};

// Calls fetch(page_token, &items, &next_page_token) for the first page and,
// with flags.all, for every page after it. On return *next holds the token
// of the page after the last one fetched ("" when there is none).
template <typename Item, typename Fetch>
grpc::Status FetchPages(const PageFlags& flags, Fetch fetch, std::vector<Item>* items,
                        std::string* next) {
  std::string token = flags.page_token;
  while (true) {
    next->clear();
    grpc::Status status = fetch(token, items, next);
    if (!status.ok()) return status;
    // An unchanged token would loop forever on a misbehaving server.
    if (!flags.all || next->empty() || *next == token) return grpc::Status::OK;
    token = *next;
  }
}

}  // namespace prclient

#endif  // POLICY_REUSE_CLIENT_PAGING_H_
