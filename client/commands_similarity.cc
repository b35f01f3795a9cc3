// similarity submit|show: measuring the similarity matrix of library
// policies (JobSpec.similarity) and showing it as a table or an SVG heatmap.
#include <iostream>
#include <memory>

#include "absl/strings/str_cat.h"
#include "client/command_util.h"
#include "client/commands.h"
#include "client/connection.h"
#include "client/describe.h"
#include "client/errors.h"
#include "client/exit_codes.h"
#include "client/files.h"
#include "client/follow.h"
#include "client/learning_flags.h"
#include "client/names.h"
#include "client/similarity_view.h"

namespace prclient {
namespace {

namespace pb = ::policyreuse::v1;

// As SubmitFlags: each wrapper field is set only when its flag was given,
// so the server's defaults apply otherwise.
struct SimilarityFlags {
  std::string domain;
  std::vector<std::string> policies;
  int trials = 0;
  int runs = 0;
  LearningFlags learning;
  std::string request_id;
  bool follow = false;
  int max_reconnects = 8;
  std::string job;
  std::string svg;

  CLI::Option* trials_opt = nullptr;
  CLI::Option* runs_opt = nullptr;
};

absl::StatusOr<pb::JobSpec> BuildSpec(const SimilarityFlags& flags) {
  pb::JobSpec spec;
  absl::StatusOr<std::string> domain = NormalizeName(kDomains, flags.domain);
  if (!domain.ok()) return domain.status();
  spec.set_domain(*domain);
  for (const std::string& policy : flags.policies) {
    absl::StatusOr<std::string> name = NormalizeName(kPolicies, policy);
    if (!name.ok()) return name.status();
    spec.add_candidate_policies(*name);
  }
  pb::SimilarityOptions* options = spec.mutable_similarity();
  if (*flags.trials_opt) options->mutable_trials()->set_value(flags.trials);
  if (*flags.runs_opt) options->mutable_runs()->set_value(flags.runs);
  flags.learning.ApplyTo(spec);
  return spec;
}

int Submit(Connection& connection, const SimilarityFlags& flags) {
  absl::StatusOr<pb::JobSpec> spec = BuildSpec(flags);
  if (!spec.ok()) return ReportLocalError(spec.status());
  return SubmitJob(connection, *std::move(spec), flags.request_id, flags.follow,
                   flags.max_reconnects);
}

int Show(Connection& connection, const SimilarityFlags& flags) {
  pb::Job job;
  if (int code = FetchJob(connection, flags.job, &job); code != kExitOk) return code;
  const std::string& name = job.name();
  if (!job.spec().has_similarity()) {
    return ReportLocalError(absl::StrCat(name, " is not a similarity job (prclient jobs get ",
                                         IdOf(name), " shows it)"));
  }
  if (job.state() != pb::JOB_STATE_SUCCEEDED) {
    std::cerr << "prclient: " << name << " is " << StateName(job.state())
              << (job.has_error() ? absl::StrCat(": ", ErrorText(job.error())) : "")
              << "; its matrix is shown once it has SUCCEEDED (prclient watch " << IdOf(name) << ")"
              << std::endl;
    return kExitJobUnsuccessful;
  }
  const pb::SimilarityMatrix& matrix = job.result().similarity_matrix();
  if (!flags.svg.empty()) {
    if (absl::Status s = WriteFileOrStdout(flags.svg, RenderSimilaritySvg(matrix, name)); !s.ok()) {
      return ReportLocalError(s);
    }
    if (flags.svg == "-") return kExitOk;  // Stdout is the SVG.
  }
  PrintOne(connection.options(), matrix,
           [&](std::ostream& out) { out << FormatSimilarityTable(matrix); });
  return kExitOk;
}

}  // namespace

void AddSimilarityCommands(CLI::App& app, Action& action) {
  auto flags = std::make_shared<SimilarityFlags>();
  CLI::App* similarity = app.add_subcommand(
      "similarity",
      "The similarity matrix of library policies: W of pi-reuse of each on each one's task");
  similarity->require_subcommand(1);

  CLI::App* submit = similarity->add_subcommand(
      "submit", "Measure the matrix of a domain's policies as a background job");
  submit->add_option("--domain", flags->domain, "Domain of the policies (ID or domains/ID)")
      ->required();
  submit
      ->add_option("--policy", flags->policies,
                   "A policy of the matrix (ID or policies/ID); repeatable. Default: every policy "
                   "of the domain")
      ->allow_extra_args(false);
  flags->trials_opt = submit->add_option("--trials", flags->trials,
                                         "Trials of pi-reuse per run of an entry (default 100)");
  flags->runs_opt =
      submit->add_option("--runs", flags->runs, "Independent runs per entry (default 10)");
  flags->learning.Register(*submit);
  submit->add_option("--request-id", flags->request_id,
                     "Idempotency key: resubmitting with it returns the first job");
  submit->add_flag("-f,--follow", flags->follow,
                   "Watch the job until it ends, then print the matrix; exit 2 unless it "
                   "SUCCEEDED");
  submit
      ->add_option("--max-reconnects", flags->max_reconnects,
                   "With --follow: reconnect attempts in a row after a dropped stream")
      ->capture_default_str();
  SetAction(submit, action, [flags](Connection& c) { return Submit(c, *flags); });

  CLI::App* show = similarity->add_subcommand(
      "show", "Print a similarity job's matrix as a table; exit 2 unless it SUCCEEDED");
  show->add_option("JOB", flags->job, "ID or jobs/ID")->required();
  show->add_option("--svg", flags->svg,
                   "Also write the matrix as an SVG heatmap to FILE ('-': stdout only)");
  SetAction(show, action, [flags](Connection& c) { return Show(c, *flags); });
}

}  // namespace prclient
