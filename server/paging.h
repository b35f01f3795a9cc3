// List pages bounded by bytes as well as by items.
//
// A page of page_size items can be far larger than any message limit (17
// maximal domains are 17 MiB), so the service fills a page item by item and
// ends it early, with a next_page_token, once the next item would take it
// past the byte budget. A page always holds at least one item, so paging
// always advances; every single item is far below the budget by the
// request limits (a map is at most 1 MiB, a task at most --max_goals goals).
//
// The store is read in small chunks, so memory per request stays near the
// budget even when page_size asks for many large items.
#ifndef POLICY_REUSE_SERVER_PAGING_H_
#define POLICY_REUSE_SERVER_PAGING_H_

#include <algorithm>
#include <cstddef>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "server/names.h"
#include "server/store.h"

namespace policy_reuse::server {

// Default of --max_message_bytes, the largest message in or out; list pages,
// the FULL view of a policy and ExportPolicy's chunks stay below it.
inline constexpr int kDefaultMaxMessageBytes = 16 << 20;

// The largest list page the server sends by default: what grpcurl and most
// gRPC clients accept (4 MiB), less room for the message's framing.
inline constexpr size_t kDefaultPageBudgetBytes = (size_t{4} << 20) - (size_t{64} << 10);

// Bytes a list page may hold under the server's --max_message_bytes: room
// for the response's other fields and framing is half the limit, at most
// 64 KiB; and never more than kDefaultPageBudgetBytes.
inline size_t PageBudgetBytes(int max_message_bytes) {
  const size_t limit = static_cast<size_t>(std::max(max_message_bytes, 1));
  return std::min(kDefaultPageBudgetBytes, limit - std::min(limit / 2, size_t{64} << 10));
}

// `fetch(n, after)` reads a store page of at most n items after key
// `after`; `key_of(item)` is an item's key (the store orders by it).
template <typename T, typename Fetch, typename KeyOf>
absl::StatusOr<Page<T>> FetchBoundedPage(int page_size, std::string after, size_t budget_bytes,
                                         int chunk, Fetch fetch, KeyOf key_of) {
  Page<T> page;
  size_t bytes = 0;
  while (static_cast<int>(page.items.size()) < page_size) {
    const int n = std::min(chunk, page_size - static_cast<int>(page.items.size()));
    absl::StatusOr<Page<T>> part = fetch(n, after);
    if (!part.ok()) return part.status();
    for (T& item : part->items) {
      // Each repeated element costs its size plus a tag and a length.
      const size_t size = item.ByteSizeLong() + 8;
      if (!page.items.empty() && bytes + size > budget_bytes) {
        page.next_key = key_of(page.items.back());
        return page;
      }
      bytes += size;
      page.items.push_back(std::move(item));
    }
    page.next_key = part->next_key;
    if (part->next_key.empty()) break;
    after = part->next_key;
  }
  return page;
}

// A page as a List response carries it.
template <typename T>
struct ListPage {
  std::vector<T> items;
  std::string next_page_token;  // Empty on the last page.
};

// One List request: checks `page_size` and `page_token` (INVALID_ARGUMENT
// naming them; a token is bound to `list` and to the canonical text of its
// `filter`), reads the page with FetchBoundedPage and makes the next token.
template <typename T, typename Fetch, typename KeyOf>
absl::StatusOr<ListPage<T>> ReadListPage(absl::string_view list, absl::string_view filter,
                                         int page_size, absl::string_view page_token,
                                         size_t budget_bytes, int chunk, Fetch fetch,
                                         KeyOf key_of) {
  absl::StatusOr<int> size = PageSize(page_size);
  if (!size.ok()) return size.status();
  absl::StatusOr<std::string> after = DecodePageToken(list, filter, page_token);
  if (!after.ok()) return after.status();
  absl::StatusOr<Page<T>> page =
      FetchBoundedPage<T>(*size, *std::move(after), budget_bytes, chunk, fetch, key_of);
  if (!page.ok()) return page.status();
  return ListPage<T>{std::move(page->items), EncodePageToken(list, filter, page->next_key)};
}

}  // namespace policy_reuse::server

#endif  // POLICY_REUSE_SERVER_PAGING_H_
