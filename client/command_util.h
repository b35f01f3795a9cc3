// Pieces shared by the commands_*.cc files: printing a result in the chosen
// output format and turning arguments into requests.
#ifndef POLICY_REUSE_CLIENT_COMMAND_UTIL_H_
#define POLICY_REUSE_CLIENT_COMMAND_UTIL_H_

#include <google/protobuf/message.h>

#include <iostream>
#include <string>
#include <vector>

#include "client/options.h"
#include "client/output.h"

namespace prclient {

// A list in the chosen format. An empty table prints kubectl's "No
// resources found." on stderr, and a partial listing says how to go on.
template <typename Item, typename PrintTable>
void PrintList(const GlobalOptions& globals, const std::vector<Item>& items,
               const std::string& next_page_token, PrintTable print_table) {
  if (globals.json()) {
    std::vector<const google::protobuf::Message*> pointers;
    for (const Item& item : items) pointers.push_back(&item);
    std::cout << ToJsonItems(pointers, next_page_token) << '\n';
    return;
  }
  if (items.empty()) {
    std::cerr << "No resources found." << std::endl;
  } else {
    print_table(std::cout, items);
  }
  if (!next_page_token.empty()) {
    std::cerr << "More results: add --all, or --page-token " << next_page_token << std::endl;
  }
}

// One resource in the chosen format: JSON, or whatever `print_table` shows.
template <typename PrintTable>
void PrintOne(const GlobalOptions& globals, const google::protobuf::Message& message,
              PrintTable print_table) {
  if (globals.json()) {
    std::cout << ToJson(message) << '\n';
  } else {
    print_table(std::cout);
  }
}

}  // namespace prclient

#endif  // POLICY_REUSE_CLIENT_COMMAND_UTIL_H_
