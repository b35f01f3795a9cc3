#include "client/follow.h"

#include <unistd.h>

#include <iostream>
#include <memory>
#include <utility>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "client/command_util.h"
#include "client/describe.h"
#include "client/errors.h"
#include "client/exit_codes.h"
#include "client/names.h"
#include "client/output.h"
#include "client/progress.h"
#include "client/watch.h"

namespace prclient {

namespace pb = ::policyreuse::v1;

namespace {

// A stream that ends OK before the job does should not happen; a few extra
// rounds cover a server that closes streams early (e.g. on drain).
constexpr int kMaxEarlyEnds = 3;

int TrialsTotal(const pb::Job& job) {
  if (job.progress().trials_total() > 0) return job.progress().trials_total();
  return job.spec().has_total_trials() ? job.spec().total_trials().value() : 0;
}

}  // namespace

bool IsTerminal(pb::JobState state) {
  return state == pb::JOB_STATE_SUCCEEDED || state == pb::JOB_STATE_FAILED ||
         state == pb::JOB_STATE_CANCELLED;
}

int ExitCodeForJob(const pb::Job& job) {
  return job.state() == pb::JOB_STATE_SUCCEEDED ? kExitOk : kExitJobUnsuccessful;
}

int FetchJob(Connection& connection, const std::string& id_or_name, pb::Job* job) {
  absl::StatusOr<std::string> name = NormalizeName(kJobs, id_or_name);
  if (!name.ok()) return ReportLocalError(name.status());
  pb::GetJobRequest request;
  request.set_name(*name);
  auto context = connection.CallContext();
  if (grpc::Status s = connection.stub().GetJob(context.get(), request, job); !s.ok()) {
    return ReportRpcError(s);
  }
  return kExitOk;
}

int FollowJob(Connection& connection, const std::string& id_or_name, const FollowOptions& options) {
  pb::Job job;
  if (int code = FetchJob(connection, id_or_name, &job); code != kExitOk) return code;
  const std::string name = job.name();

  const bool people = !options.events_json && !connection.options().json();
  std::unique_ptr<ProgressDisplay> display;
  if (people) {
    ProgressDisplay::Options display_options;
    display_options.live = isatty(STDOUT_FILENO) != 0;
    display_options.trials_total = TrialsTotal(job);
    display = std::make_unique<ProgressDisplay>(std::cout, display_options);
  }

  WatchOptions watch;
  watch.after_sequence = options.after_sequence;
  watch.max_reconnects = options.max_reconnects;
  auto on_event = [&](const pb::JobEvent& event) {
    watch.after_sequence = event.sequence();
    if (options.events_json) {
      std::cout << ToJsonLine(event) << '\n' << std::flush;
    } else if (display != nullptr) {
      display->OnEvent(event);
    }
  };
  auto on_reconnect = [&](const Reconnect& r) {
    const std::string note =
        absl::StrCat("stream lost (", StatusCodeName(r.cause.error_code()), ": ",
                     r.cause.error_message(), "); reconnecting after event ", r.after_sequence,
                     " in ", absl::StrFormat("%.1f", r.delay.count() / 1000.0), "s (attempt ",
                     r.attempt, " of ", watch.max_reconnects, ")");
    // Stdout may be a JSON stream; the note is for a person.
    if (display != nullptr) {
      display->Note(note);
    } else {
      std::cerr << "prclient: " << note << std::endl;
    }
  };

  for (int round = 0;; ++round) {
    grpc::Status status = WatchEvents(connection, name, watch, on_event, on_reconnect);
    if (display != nullptr) display->Finish();
    if (!status.ok()) return ReportRpcError(status);
    if (int code = FetchJob(connection, name, &job); code != kExitOk) return code;
    if (IsTerminal(job.state()) || round >= kMaxEarlyEnds) break;
  }
  if (!IsTerminal(job.state())) {
    return ReportLocalError(absl::StrCat("the event stream of ", name, " ended while the job is ",
                                         StateName(job.state())));
  }

  if (connection.options().json() && !options.events_json) {
    std::cout << ToJson(job) << '\n';
  } else if (people) {
    std::cout << '\n';
    PrintJobOutcome(std::cout, job);
  }
  return ExitCodeForJob(job);
}

int SubmitJob(Connection& connection, policyreuse::v1::JobSpec spec, const std::string& request_id,
              bool follow, int max_reconnects) {
  policyreuse::v1::SubmitTaskRequest request;
  *request.mutable_spec() = std::move(spec);
  request.set_request_id(request_id);
  policyreuse::v1::Job job;
  auto context = connection.CallContext();
  if (grpc::Status s = connection.stub().SubmitTask(context.get(), request, &job); !s.ok()) {
    return ReportRpcError(s);
  }
  // On stderr, so that scripts reading the job name from stdout still can.
  for (const std::string& warning : job.warnings()) {
    std::cerr << "prclient: warning: " << warning << std::endl;
  }
  if (!follow) {
    PrintOne(connection.options(), job, [&](std::ostream& out) { out << job.name() << '\n'; });
    return kExitOk;
  }
  if (!connection.options().json()) std::cout << job.name() << " submitted" << std::endl;
  FollowOptions options;
  options.max_reconnects = max_reconnects;
  return FollowJob(connection, job.name(), options);
}

}  // namespace prclient
