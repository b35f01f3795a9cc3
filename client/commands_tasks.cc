// submit-task and watch: starting a job and following it to its end.
#include <memory>

#include "client/command_util.h"
#include "client/commands.h"
#include "client/connection.h"
#include "client/errors.h"
#include "client/exit_codes.h"
#include "client/follow.h"
#include "client/learning_flags.h"
#include "client/names.h"

namespace prclient {
namespace {

namespace pb = ::policyreuse::v1;

// The JobSpec fields that are wrapper messages in the proto are set only
// when their flag was given, so the server's defaults apply otherwise; that
// is why each is paired with the CLI11 option that tells whether it was.
struct SubmitFlags {
  std::string domain;
  std::vector<std::string> goals;
  std::vector<std::string> candidates;
  bool from_scratch = false;
  int total_trials = 0;
  int selection_trials = 0;
  int reuse_trials = 0;
  LearningFlags learning;
  bool skip_library = false;
  std::string policy_id;
  std::string display_name;
  std::vector<std::string> labels;
  std::string request_id;
  bool follow = false;
  int max_reconnects = 8;
  std::string method;  // table2, prq, bandit, scratch; empty: the server's.
  double tau_initial = 0;
  double tau_step = 0;
  std::string omega;  // greedy, epsilon-greedy; empty: the server's.
  double omega_greedy_probability = 0;
  double omega_greedy_probability_step = 0;
  std::string library;  // always, never, novel; empty: the server's.
  double delta = 0;
  std::string prior_similarity_job;       // A similarity job the prior ranks by, or "latest".
  std::vector<std::string> prior_labels;  // key=value labels the prior ranks by.

  CLI::Option* tau_initial_opt = nullptr;
  CLI::Option* tau_step_opt = nullptr;
  CLI::Option* omega_greedy_probability_opt = nullptr;
  CLI::Option* omega_greedy_probability_step_opt = nullptr;
  CLI::Option* delta_opt = nullptr;
  CLI::Option* total_trials_opt = nullptr;
  CLI::Option* selection_trials_opt = nullptr;
  CLI::Option* reuse_trials_opt = nullptr;
};

struct WatchFlags {
  std::string job;
  int64_t after = 0;
  bool events = false;
  int max_reconnects = 8;
};

absl::StatusOr<pb::JobSpec> BuildSpec(const SubmitFlags& flags) {
  pb::JobSpec spec;
  absl::StatusOr<std::string> domain = NormalizeName(kDomains, flags.domain);
  if (!domain.ok()) return domain.status();
  spec.set_domain(*domain);
  absl::StatusOr<pb::Task> task = ParseTask(flags.goals);
  if (!task.ok()) return task.status();
  *spec.mutable_task() = *task;
  for (const std::string& candidate : flags.candidates) {
    absl::StatusOr<std::string> name = NormalizeName(kPolicies, candidate);
    if (!name.ok()) return name.status();
    spec.add_candidate_policies(*name);
  }
  spec.set_from_scratch(flags.from_scratch);
  if (*flags.total_trials_opt) spec.mutable_total_trials()->set_value(flags.total_trials);
  if (*flags.selection_trials_opt)
    spec.mutable_selection_trials()->set_value(flags.selection_trials);
  if (*flags.reuse_trials_opt) spec.mutable_reuse_trials()->set_value(flags.reuse_trials);
  flags.learning.ApplyTo(spec);
  spec.set_skip_library(flags.skip_library);
  if (!flags.policy_id.empty()) {
    absl::StatusOr<std::string> name = NormalizeName(kPolicies, flags.policy_id);
    if (!name.ok()) return name.status();
    spec.set_policy_id(IdOf(*name));
  }
  spec.set_policy_display_name(flags.display_name);
  absl::StatusOr<std::map<std::string, std::string>> labels = ParseLabels(flags.labels);
  if (!labels.ok()) return labels.status();
  spec.mutable_policy_labels()->insert(labels->begin(), labels->end());
  // The CLI's names are the enums' without their prefix, lowercase.
  if (flags.method == "table2") spec.set_method(pb::REUSE_METHOD_TABLE2);
  if (flags.method == "prq") spec.set_method(pb::REUSE_METHOD_PRQ);
  if (flags.method == "bandit") spec.set_method(pb::REUSE_METHOD_BANDIT);
  if (flags.method == "scratch") spec.set_method(pb::REUSE_METHOD_SCRATCH);
  pb::MethodOptions options;
  if (*flags.tau_initial_opt) options.mutable_tau_initial()->set_value(flags.tau_initial);
  if (*flags.tau_step_opt) options.mutable_tau_step()->set_value(flags.tau_step);
  if (flags.omega == "greedy") options.set_omega_strategy(pb::OMEGA_STRATEGY_GREEDY);
  if (flags.omega == "epsilon-greedy")
    options.set_omega_strategy(pb::OMEGA_STRATEGY_EPSILON_GREEDY);
  if (*flags.omega_greedy_probability_opt)
    options.mutable_omega_greedy_probability()->set_value(flags.omega_greedy_probability);
  if (*flags.omega_greedy_probability_step_opt)
    options.mutable_omega_greedy_probability_step()->set_value(flags.omega_greedy_probability_step);
  if (options.ByteSizeLong() > 0) *spec.mutable_method_options() = options;
  if (flags.library == "always") spec.set_library(pb::LIBRARY_RULE_ALWAYS);
  if (flags.library == "never") spec.set_library(pb::LIBRARY_RULE_NEVER);
  if (flags.library == "novel") spec.set_library(pb::LIBRARY_RULE_NOVEL);
  if (*flags.delta_opt) spec.mutable_library_delta()->set_value(flags.delta);
  if (flags.prior_similarity_job == "latest") {
    spec.set_prior_similarity_job("latest");  // The server resolves it.
  } else if (!flags.prior_similarity_job.empty()) {
    absl::StatusOr<std::string> name = NormalizeName(kJobs, flags.prior_similarity_job);
    if (!name.ok()) return name.status();
    spec.set_prior_similarity_job(*name);
  }
  absl::StatusOr<std::map<std::string, std::string>> prior_labels = ParseLabels(flags.prior_labels);
  if (!prior_labels.ok()) return prior_labels.status();
  spec.mutable_prior_labels()->insert(prior_labels->begin(), prior_labels->end());
  return spec;
}

int Submit(Connection& connection, const SubmitFlags& flags) {
  absl::StatusOr<pb::JobSpec> spec = BuildSpec(flags);
  if (!spec.ok()) return ReportLocalError(spec.status());
  return SubmitJob(connection, *std::move(spec), flags.request_id, flags.follow,
                   flags.max_reconnects);
}

int Watch(Connection& connection, const WatchFlags& flags) {
  FollowOptions follow;
  follow.after_sequence = flags.after;
  follow.events_json = flags.events;
  follow.max_reconnects = flags.max_reconnects;
  return FollowJob(connection, flags.job, follow);
}

}  // namespace

void AddTaskCommands(CLI::App& app, Action& action) {
  auto flags = std::make_shared<SubmitFlags>();
  CLI::App* submit = app.add_subcommand(
      "submit-task", "Learn a task by Policy Reuse (or from scratch) as a background job");
  submit->add_option("--domain", flags->domain, "Domain of the task (ID or domains/ID)")
      ->required();
  submit->add_option("--goal", flags->goals, "A goal cell x,y (column,row); repeatable")
      ->required()
      ->allow_extra_args(false);
  submit
      ->add_option("--candidate", flags->candidates,
                   "A library policy to choose from (ID or policies/ID); repeatable. "
                   "Default: every policy of the domain")
      ->allow_extra_args(false);
  submit->add_flag("--from-scratch", flags->from_scratch,
                   "Learn with epsilon-greedy Q-learning, reusing nothing");
  flags->total_trials_opt =
      submit->add_option("--total-trials", flags->total_trials, "K = K_s + K_r (default 2000)");
  flags->selection_trials_opt = submit->add_option("--selection-trials", flags->selection_trials,
                                                   "K_s, trials scoring candidates (default 100)");
  flags->reuse_trials_opt =
      submit->add_option("--reuse-trials", flags->reuse_trials,
                         "K_r, trials reusing the chosen policy (default 1900)");
  flags->learning.Register(*submit);
  submit
      ->add_option("--method", flags->method,
                   "How to learn: table2 (the paper's, default), prq, bandit, scratch "
                   "(docs/methods.md)")
      ->check(CLI::IsMember({"table2", "prq", "bandit", "scratch"}));
  flags->tau_initial_opt =
      submit->add_option("--tau-initial", flags->tau_initial,
                         "prq/bandit: the softmax's tau at episode 0 (default 0)");
  flags->tau_step_opt = submit->add_option("--tau-step", flags->tau_step,
                                           "prq/bandit: delta tau per episode (default 0.05)");
  submit
      ->add_option("--omega", flags->omega,
                   "prq/bandit: how the new policy acts: greedy (default) or epsilon-greedy")
      ->check(CLI::IsMember({"greedy", "epsilon-greedy"}));
  flags->omega_greedy_probability_opt = submit->add_option(
      "--omega-greedy-probability", flags->omega_greedy_probability,
      "--omega epsilon-greedy: probability of the greedy action at episode 0 (default 0)");
  flags->omega_greedy_probability_step_opt =
      submit->add_option("--omega-greedy-probability-step", flags->omega_greedy_probability_step,
                         "--omega epsilon-greedy: its growth per episode (default 0.0005)");
  submit
      ->add_option("--library", flags->library,
                   "Whether the learned policy joins the library: always (default), never, or "
                   "novel (only if no past policy reaches delta times its gain)")
      ->check(CLI::IsMember({"always", "never", "novel"}));
  flags->delta_opt =
      submit->add_option("--delta", flags->delta, "--library novel: delta in [0,1] (default 0.5)");
  submit->add_option("--prior-similarity-job", flags->prior_similarity_job,
                     "A finished similarity job (ID or jobs/ID) whose matrix ranks a library "
                     "larger than the budget (see prclient similarity); 'latest': the newest of "
                     "the domain, which the job's spec then names");
  submit
      ->add_option("--prior-label", flags->prior_labels,
                   "Label key=value the prior ranks by first (policies with more of them "
                   "first) when the library is larger than the budget; repeatable")
      ->allow_extra_args(false);
  submit->add_flag("--skip-library", flags->skip_library,
                   "Do not add the learned policy to the library");
  submit->add_option("--policy-id", flags->policy_id,
                     "Id of the learned policy (ID or policies/ID)");
  submit->add_option("--display-name", flags->display_name, "Display name of the learned policy");
  submit->add_option("--label", flags->labels, "Label key=value of the learned policy; repeatable")
      ->allow_extra_args(false);
  submit->add_option("--request-id", flags->request_id,
                     "Idempotency key: resubmitting with it returns the first job");
  submit->add_flag("-f,--follow", flags->follow,
                   "Watch the job until it ends; exit 2 unless it SUCCEEDED");
  submit
      ->add_option("--max-reconnects", flags->max_reconnects,
                   "With --follow: reconnect attempts in a row after a dropped stream")
      ->capture_default_str();
  SetAction(submit, action, [flags](Connection& c) { return Submit(c, *flags); });

  auto watch_flags = std::make_shared<WatchFlags>();
  CLI::App* watch = app.add_subcommand(
      "watch", "Follow a job's progress until it ends; exit 2 unless it SUCCEEDED");
  watch->add_option("JOB", watch_flags->job, "ID or jobs/ID")->required();
  watch
      ->add_option("--after", watch_flags->after,
                   "Show only events after this sequence number (0: from the start)")
      ->check(CLI::NonNegativeNumber);
  watch->add_flag("--events", watch_flags->events,
                  "Print every event as one line of protobuf JSON instead of the progress display");
  watch
      ->add_option("--max-reconnects", watch_flags->max_reconnects,
                   "Reconnect attempts in a row after a dropped stream")
      ->capture_default_str();
  SetAction(watch, action, [watch_flags](Connection& c) { return Watch(c, *watch_flags); });
}

}  // namespace prclient
