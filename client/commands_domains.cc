// domains list|get|create|delete.
#include <memory>

#include "absl/strings/str_cat.h"
#include "client/command_util.h"
#include "client/commands.h"
#include "client/connection.h"
#include "client/describe.h"
#include "client/errors.h"
#include "client/exit_codes.h"
#include "client/files.h"
#include "client/names.h"
#include "client/paging.h"

namespace prclient {
namespace {

namespace pb = ::policyreuse::v1;

struct DomainFlags {
  std::string domain;
  std::string map_file;
  PageFlags pages;
};

int List(Connection& connection, const DomainFlags& flags) {
  std::vector<pb::Domain> domains;
  std::string next;
  auto fetch = [&](const std::string& token, std::vector<pb::Domain>* out, std::string* next_out) {
    pb::ListDomainsRequest request;
    request.set_page_size(flags.pages.page_size);
    request.set_page_token(token);
    pb::ListDomainsResponse response;
    auto context = connection.CallContext();
    grpc::Status status = connection.stub().ListDomains(context.get(), request, &response);
    out->insert(out->end(), response.domains().begin(), response.domains().end());
    *next_out = response.next_page_token();
    return status;
  };
  if (grpc::Status s = FetchPages(flags.pages, fetch, &domains, &next); !s.ok()) {
    return ReportRpcError(s);
  }
  PrintList(connection.options(), domains, next, PrintDomainsTable);
  return kExitOk;
}

int Get(Connection& connection, const DomainFlags& flags) {
  absl::StatusOr<std::string> name = NormalizeName(kDomains, flags.domain);
  if (!name.ok()) return ReportLocalError(name.status());
  pb::GetDomainRequest request;
  request.set_name(*name);
  pb::Domain domain;
  auto context = connection.CallContext();
  if (grpc::Status s = connection.stub().GetDomain(context.get(), request, &domain); !s.ok()) {
    return ReportRpcError(s);
  }
  PrintOne(connection.options(), domain,
           [&](std::ostream& out) { PrintDomainDetails(out, domain); });
  return kExitOk;
}

int Create(Connection& connection, const DomainFlags& flags) {
  absl::StatusOr<std::string> name = NormalizeName(kDomains, flags.domain);
  if (!name.ok()) return ReportLocalError(name.status());
  absl::StatusOr<std::string> map = ReadFileOrStdin(flags.map_file);
  if (!map.ok()) return ReportLocalError(map.status());
  pb::CreateDomainRequest request;
  request.set_domain_id(IdOf(*name));
  request.mutable_domain()->set_map_text(*map);
  pb::Domain domain;
  auto context = connection.CallContext();
  if (grpc::Status s = connection.stub().CreateDomain(context.get(), request, &domain); !s.ok()) {
    return ReportRpcError(s);
  }
  PrintOne(connection.options(), domain,
           [&](std::ostream& out) { out << domain.name() << " created\n"; });
  return kExitOk;
}

int Delete(Connection& connection, const DomainFlags& flags) {
  absl::StatusOr<std::string> name = NormalizeName(kDomains, flags.domain);
  if (!name.ok()) return ReportLocalError(name.status());
  pb::DeleteDomainRequest request;
  request.set_name(*name);
  google::protobuf::Empty empty;
  auto context = connection.CallContext();
  if (grpc::Status s = connection.stub().DeleteDomain(context.get(), request, &empty); !s.ok()) {
    return ReportRpcError(s);
  }
  PrintOne(connection.options(), empty, [&](std::ostream& out) { out << *name << " deleted\n"; });
  return kExitOk;
}

}  // namespace

void AddDomainCommands(CLI::App& app, Action& action) {
  auto flags = std::make_shared<DomainFlags>();
  CLI::App* domains = app.add_subcommand("domains", "Grid maps that tasks are defined on");
  domains->require_subcommand(1);

  CLI::App* list = domains->add_subcommand("list", "List domains");
  flags->pages.Register(*list);
  SetAction(list, action, [flags](Connection& c) { return List(c, *flags); });

  CLI::App* get = domains->add_subcommand("get", "Show a domain and its map");
  get->add_option("DOMAIN", flags->domain, "ID or domains/ID")->required();
  SetAction(get, action, [flags](Connection& c) { return Get(c, *flags); });

  CLI::App* create = domains->add_subcommand("create", "Create a domain from a map file");
  create
      ->add_option("ID", flags->domain,
                   "1-63 lowercase letters, digits and '-', starting with a letter")
      ->required();
  create
      ->add_option("--map-file", flags->map_file,
                   "Map text: one line per row, '#' wall, '.' free ('-' for stdin)")
      ->required();
  SetAction(create, action, [flags](Connection& c) { return Create(c, *flags); });

  CLI::App* del =
      domains->add_subcommand("delete", "Delete a domain (fails while policies or jobs use it)");
  del->add_option("DOMAIN", flags->domain, "ID or domains/ID")->required();
  SetAction(del, action, [flags](Connection& c) { return Delete(c, *flags); });
}

}  // namespace prclient
