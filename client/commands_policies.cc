// policies list|get|import|export|delete.
#include <unistd.h>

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
#include "client/qtable_file.h"

namespace prclient {
namespace {

namespace pb = ::policyreuse::v1;

struct PolicyFlags {
  std::string policy;
  std::string domain;
  std::vector<std::string> goals;
  std::vector<std::string> labels;
  PageFlags pages;
  bool full = false;
  // import
  std::string file;
  std::string policy_id;
  std::string display_name;
  // export
  std::string format = "binary";
  std::string out = "-";
  bool out_given = false;
};

int List(Connection& connection, const PolicyFlags& flags) {
  pb::ListPoliciesRequest filter;
  if (!flags.domain.empty()) {
    absl::StatusOr<std::string> domain = NormalizeName(kDomains, flags.domain);
    if (!domain.ok()) return ReportLocalError(domain.status());
    filter.set_domain(*domain);
  }
  if (!flags.goals.empty()) {
    absl::StatusOr<pb::Task> task = ParseTask(flags.goals);
    if (!task.ok()) return ReportLocalError(task.status());
    *filter.mutable_task() = *task;
  }
  absl::StatusOr<std::map<std::string, std::string>> labels = ParseLabels(flags.labels);
  if (!labels.ok()) return ReportLocalError(labels.status());
  filter.mutable_labels()->insert(labels->begin(), labels->end());
  filter.set_page_size(flags.pages.page_size);

  std::vector<pb::Policy> policies;
  std::string next;
  auto fetch = [&](const std::string& token, std::vector<pb::Policy>* out, std::string* next_out) {
    pb::ListPoliciesRequest request = filter;
    request.set_page_token(token);
    pb::ListPoliciesResponse response;
    auto context = connection.CallContext();
    grpc::Status status = connection.stub().ListPolicies(context.get(), request, &response);
    out->insert(out->end(), response.policies().begin(), response.policies().end());
    *next_out = response.next_page_token();
    return status;
  };
  if (grpc::Status s = FetchPages(flags.pages, fetch, &policies, &next); !s.ok()) {
    return ReportRpcError(s);
  }
  PrintList(connection.options(), policies, next, PrintPoliciesTable);
  return kExitOk;
}

int Get(Connection& connection, const PolicyFlags& flags) {
  absl::StatusOr<std::string> name = NormalizeName(kPolicies, flags.policy);
  if (!name.ok()) return ReportLocalError(name.status());
  pb::GetPolicyRequest request;
  request.set_name(*name);
  request.set_view(flags.full ? pb::POLICY_VIEW_FULL : pb::POLICY_VIEW_BASIC);
  pb::Policy policy;
  auto context = connection.CallContext();
  if (grpc::Status s = connection.stub().GetPolicy(context.get(), request, &policy); !s.ok()) {
    return ReportRpcError(s);
  }
  PrintOne(connection.options(), policy, [&](std::ostream& out) {
    // The map is only needed to draw the greedy policy on; without it the
    // letters are shown as they are.
    pb::Domain domain;
    bool have_domain = false;
    if (flags.full) {
      pb::GetDomainRequest domain_request;
      domain_request.set_name(policy.domain());
      auto domain_context = connection.CallContext();
      have_domain = connection.stub().GetDomain(domain_context.get(), domain_request, &domain).ok();
    }
    PrintPolicyDetails(out, policy, have_domain ? &domain : nullptr);
  });
  return kExitOk;
}

int Import(Connection& connection, const PolicyFlags& flags) {
  pb::ImportPolicyRequest request;
  pb::Policy& policy = *request.mutable_policy();
  absl::StatusOr<std::string> domain = NormalizeName(kDomains, flags.domain);
  if (!domain.ok()) return ReportLocalError(domain.status());
  policy.set_domain(*domain);
  absl::StatusOr<pb::Task> task = ParseTask(flags.goals);
  if (!task.ok()) return ReportLocalError(task.status());
  *policy.mutable_task() = *task;
  absl::StatusOr<std::map<std::string, std::string>> labels = ParseLabels(flags.labels);
  if (!labels.ok()) return ReportLocalError(labels.status());
  policy.mutable_labels()->insert(labels->begin(), labels->end());
  policy.set_display_name(flags.display_name);
  if (!flags.policy_id.empty()) {
    absl::StatusOr<std::string> name = NormalizeName(kPolicies, flags.policy_id);
    if (!name.ok()) return ReportLocalError(name.status());
    request.set_policy_id(IdOf(*name));
  }
  absl::StatusOr<std::string> bytes = ReadFileOrStdin(flags.file);
  if (!bytes.ok()) return ReportLocalError(bytes.status());
  absl::StatusOr<std::string> table = QTableFileToBinary(*bytes);
  if (!table.ok())
    return ReportLocalError(absl::StrCat(flags.file, ": ", table.status().message()));
  bytes->clear();
  bytes->shrink_to_fit();
  request.set_format(pb::EXPORT_FORMAT_BINARY);

  // The metadata alone, then the table in chunks of 64 KiB, the size
  // ExportPolicy sends: a table of any size passes the server's per-message
  // limit (--max_message_bytes, 16 MiB by default) with a wide margin.
  constexpr size_t kChunkBytes = size_t{64} << 10;
  pb::Policy imported;
  auto context = connection.CallContext();
  std::unique_ptr<grpc::ClientWriter<pb::ImportPolicyRequest>> writer =
      connection.stub().ImportPolicy(context.get(), &imported);
  bool open = writer->Write(request);
  const absl::string_view data = *table;
  pb::ImportPolicyRequest chunk;
  for (size_t offset = 0; open && offset < data.size(); offset += kChunkBytes) {
    chunk.set_data(std::string(data.substr(offset, kChunkBytes)));
    open = writer->Write(chunk);  // False: the server answered early; Finish says why.
  }
  writer->WritesDone();
  if (grpc::Status s = writer->Finish(); !s.ok()) return ReportRpcError(s);
  PrintOne(connection.options(), imported, [&](std::ostream& out) {
    out << imported.name() << " imported (measured gain " << FormatGain(imported.measured_gain())
        << ")\n";
  });
  return kExitOk;
}

int Export(Connection& connection, const PolicyFlags& flags) {
  absl::StatusOr<std::string> name = NormalizeName(kPolicies, flags.policy);
  if (!name.ok()) return ReportLocalError(name.status());
  const bool json = flags.format == "json";
  if (!json && flags.out == "-" && !flags.out_given && isatty(STDOUT_FILENO)) {
    return ReportLocalError(
        "refusing to write a binary Q table to a terminal; use --out PATH, --out - or "
        "--format json");
  }
  pb::ExportPolicyRequest request;
  request.set_name(*name);
  request.set_format(json ? pb::EXPORT_FORMAT_JSON : pb::EXPORT_FORMAT_BINARY);
  auto context = connection.CallContext();
  auto reader = connection.stub().ExportPolicy(context.get(), request);
  pb::ExportPolicyResponse chunk;
  pb::Policy policy;
  std::string data;
  bool first = true;
  while (reader->Read(&chunk)) {
    if (first) policy = chunk.policy();
    first = false;
    data += chunk.data();
  }
  if (grpc::Status s = reader->Finish(); !s.ok()) return ReportRpcError(s);
  // Check before writing, so that a file on disk is always one that imports.
  absl::StatusOr<pb::QTable> table = DecodeQTableFile(data);
  if (!table.ok()) {
    return ReportLocalError(
        absl::StrCat("the server sent a Q table that does not decode: ", table.status().message()));
  }
  if (absl::Status s = WriteFileOrStdout(flags.out, data); !s.ok()) return ReportLocalError(s);
  if (flags.out == "-") return kExitOk;
  PrintOne(connection.options(), policy, [&](std::ostream& out) {
    out << "wrote " << policy.name() << " to " << flags.out << " (" << table->num_states()
        << " states, " << flags.format << ", " << data.size() << " bytes)\n";
  });
  return kExitOk;
}

int Delete(Connection& connection, const PolicyFlags& flags) {
  absl::StatusOr<std::string> name = NormalizeName(kPolicies, flags.policy);
  if (!name.ok()) return ReportLocalError(name.status());
  pb::DeletePolicyRequest request;
  request.set_name(*name);
  google::protobuf::Empty empty;
  auto context = connection.CallContext();
  if (grpc::Status s = connection.stub().DeletePolicy(context.get(), request, &empty); !s.ok()) {
    return ReportRpcError(s);
  }
  PrintOne(connection.options(), empty, [&](std::ostream& out) { out << *name << " deleted\n"; });
  return kExitOk;
}

}  // namespace

void AddPolicyCommands(CLI::App& app, Action& action) {
  auto flags = std::make_shared<PolicyFlags>();
  CLI::App* policies = app.add_subcommand("policies", "The library of learned policies");
  policies->require_subcommand(1);

  CLI::App* list = policies->add_subcommand("list", "List policies, optionally filtered");
  list->add_option("--domain", flags->domain, "Only policies of this domain (ID or domains/ID)");
  list->add_option("--goal", flags->goals, "Only policies of exactly this goal set; repeatable")
      ->allow_extra_args(false);
  list->add_option("--label", flags->labels, "Only policies with this label; repeatable")
      ->allow_extra_args(false);
  flags->pages.Register(*list);
  SetAction(list, action, [flags](Connection& c) { return List(c, *flags); });

  CLI::App* get = policies->add_subcommand("get", "Show a policy");
  get->add_option("POLICY", flags->policy, "ID or policies/ID")->required();
  get->add_flag("--full", flags->full,
                "Also fetch the Q table and greedy actions (drawn on the map in table output; "
                "the values themselves only in --output json)");
  SetAction(get, action, [flags](Connection& c) { return Get(c, *flags); });

  CLI::App* import = policies->add_subcommand("import", "Add a Q table file to the library");
  import->add_option("--domain", flags->domain, "Domain of the policy (ID or domains/ID)")
      ->required();
  import->add_option("--goal", flags->goals, "A goal cell x,y of the policy's task; repeatable")
      ->required()
      ->allow_extra_args(false);
  import
      ->add_option("--file", flags->file,
                   "Q table: binary PRQT or JSON, as `policies export` writes ('-' for stdin)")
      ->required();
  import->add_option("--policy-id", flags->policy_id, "Id of the new policy (server picks one)");
  import->add_option("--display-name", flags->display_name, "Display name");
  import->add_option("--label", flags->labels, "Label key=value; repeatable")
      ->allow_extra_args(false);
  SetAction(import, action, [flags](Connection& c) { return Import(c, *flags); });

  CLI::App* exp = policies->add_subcommand("export", "Download a policy's Q table");
  exp->add_option("POLICY", flags->policy, "ID or policies/ID")->required();
  exp->add_option("--format", flags->format, "binary (PRQT) or json")
      ->check(CLI::IsMember({"binary", "json"}))
      ->capture_default_str();
  exp->add_option("--out", flags->out, "File to write, or '-' for stdout")
      ->capture_default_str()
      ->each([flags](const std::string&) { flags->out_given = true; });
  SetAction(exp, action, [flags](Connection& c) { return Export(c, *flags); });

  CLI::App* del = policies->add_subcommand("delete", "Remove a policy from the library");
  del->add_option("POLICY", flags->policy, "ID or policies/ID")->required();
  SetAction(del, action, [flags](Connection& c) { return Delete(c, *flags); });
}

}  // namespace prclient
