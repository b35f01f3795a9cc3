// jobs list|get|cancel|delete.
#include <memory>

#include "client/command_util.h"
#include "client/commands.h"
#include "client/connection.h"
#include "client/describe.h"
#include "client/errors.h"
#include "client/exit_codes.h"
#include "client/follow.h"
#include "client/names.h"
#include "client/paging.h"

namespace prclient {
namespace {

namespace pb = ::policyreuse::v1;

struct JobFlags {
  std::string job;
  std::string state;
  PageFlags pages;
};

int List(Connection& connection, const JobFlags& flags) {
  pb::ListJobsRequest filter;
  if (!flags.state.empty()) {
    absl::StatusOr<pb::JobState> state = ParseJobState(flags.state);
    if (!state.ok()) return ReportLocalError(state.status());
    filter.set_state(*state);
  }
  filter.set_page_size(flags.pages.page_size);
  std::vector<pb::Job> jobs;
  std::string next;
  auto fetch = [&](const std::string& token, std::vector<pb::Job>* out, std::string* next_out) {
    pb::ListJobsRequest request = filter;
    request.set_page_token(token);
    pb::ListJobsResponse response;
    auto context = connection.CallContext();
    grpc::Status status = connection.stub().ListJobs(context.get(), request, &response);
    out->insert(out->end(), response.jobs().begin(), response.jobs().end());
    *next_out = response.next_page_token();
    return status;
  };
  if (grpc::Status s = FetchPages(flags.pages, fetch, &jobs, &next); !s.ok()) {
    return ReportRpcError(s);
  }
  PrintList(connection.options(), jobs, next, PrintJobsTable);
  return kExitOk;
}

int Get(Connection& connection, const JobFlags& flags) {
  pb::Job job;
  if (int code = FetchJob(connection, flags.job, &job); code != kExitOk) return code;
  PrintOne(connection.options(), job, [&](std::ostream& out) { PrintJobDetails(out, job); });
  return kExitOk;
}

int Cancel(Connection& connection, const JobFlags& flags) {
  absl::StatusOr<std::string> name = NormalizeName(kJobs, flags.job);
  if (!name.ok()) return ReportLocalError(name.status());
  pb::CancelJobRequest request;
  request.set_name(*name);
  pb::Job job;
  auto context = connection.CallContext();
  if (grpc::Status s = connection.stub().CancelJob(context.get(), request, &job); !s.ok()) {
    return ReportRpcError(s);
  }
  PrintOne(connection.options(), job,
           [&](std::ostream& out) { out << job.name() << ": " << StateName(job.state()) << '\n'; });
  return kExitOk;
}

int Delete(Connection& connection, const JobFlags& flags) {
  absl::StatusOr<std::string> name = NormalizeName(kJobs, flags.job);
  if (!name.ok()) return ReportLocalError(name.status());
  pb::DeleteJobRequest request;
  request.set_name(*name);
  google::protobuf::Empty empty;
  auto context = connection.CallContext();
  if (grpc::Status s = connection.stub().DeleteJob(context.get(), request, &empty); !s.ok()) {
    return ReportRpcError(s);
  }
  PrintOne(connection.options(), empty, [&](std::ostream& out) { out << *name << " deleted\n"; });
  return kExitOk;
}

}  // namespace

void AddJobCommands(CLI::App& app, Action& action) {
  auto flags = std::make_shared<JobFlags>();
  CLI::App* jobs = app.add_subcommand("jobs", "Runs of Policy Reuse (see also submit-task, watch)");
  jobs->require_subcommand(1);

  CLI::App* list = jobs->add_subcommand("list", "List jobs");
  list->add_option("--state", flags->state,
                   "Only jobs in this state: queued, running, succeeded, failed or cancelled");
  flags->pages.Register(*list);
  SetAction(list, action, [flags](Connection& c) { return List(c, *flags); });

  CLI::App* get = jobs->add_subcommand("get", "Show a job: its spec, progress and result");
  get->add_option("JOB", flags->job, "ID or jobs/ID")->required();
  SetAction(get, action, [flags](Connection& c) { return Get(c, *flags); });

  CLI::App* cancel = jobs->add_subcommand("cancel", "Cancel a queued or running job");
  cancel->add_option("JOB", flags->job, "ID or jobs/ID")->required();
  SetAction(cancel, action, [flags](Connection& c) { return Cancel(c, *flags); });

  CLI::App* remove = jobs->add_subcommand("delete", "Delete an ended job and its events");
  remove->add_option("JOB", flags->job, "ID or jobs/ID")->required();
  SetAction(remove, action, [flags](Connection& c) { return Delete(c, *flags); });
}

}  // namespace prclient
