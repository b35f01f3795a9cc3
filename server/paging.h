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

#include "absl/status/statusor.h"
#include "server/store.h"

namespace policy_reuse::server {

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

}  // namespace policy_reuse::server

#endif  // POLICY_REUSE_SERVER_PAGING_H_
