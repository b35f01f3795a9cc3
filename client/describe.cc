#include "client/describe.h"

#include <map>
#include <sstream>

#include "absl/strings/ascii.h"
#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "absl/strings/str_split.h"
#include "absl/strings/strip.h"
#include "client/errors.h"
#include "client/names.h"
#include "client/output.h"
#include "client/similarity_view.h"

namespace prclient {
namespace {

namespace pb = ::policyreuse::v1;

std::string Labels(const google::protobuf::Map<std::string, std::string>& labels) {
  // Map iteration order is unspecified; sort so output is stable.
  std::map<std::string, std::string> sorted(labels.begin(), labels.end());
  return absl::StrJoin(sorted, ",", absl::PairFormatter("="));
}

std::string OrDash(const std::string& s) { return s.empty() ? "-" : s; }

std::string Progress(const pb::JobProgress& p) {
  return absl::StrCat(p.trials_done(), "/", p.trials_total());
}

// A wrapper field's value, or "default" when unset (the server fills them
// in, so this shows only for jobs of an older or partial server).
template <typename Wrapper>
std::string ValueOr(bool has, const Wrapper& wrapper) {
  return has ? absl::StrCat(wrapper.value()) : std::string("default");
}

std::string Trials(const pb::JobSpec& spec) {
  return absl::StrCat("K=", ValueOr(spec.has_total_trials(), spec.total_trials()),
                      "  K_s=", ValueOr(spec.has_selection_trials(), spec.selection_trials()),
                      "  K_r=", ValueOr(spec.has_reuse_trials(), spec.reuse_trials()));
}

std::string Parameters(const pb::JobSpec& spec) {
  return absl::StrCat("alpha=", ValueOr(spec.has_alpha(), spec.alpha()),
                      "  gamma=", ValueOr(spec.has_gamma(), spec.gamma()),
                      "  H=", ValueOr(spec.has_horizon(), spec.horizon()),
                      "  psi=", ValueOr(spec.has_psi(), spec.psi()),
                      "  upsilon=", ValueOr(spec.has_upsilon(), spec.upsilon()));
}

std::string Candidates(const pb::JobSpec& spec) {
  if (spec.from_scratch()) return "none (learning from scratch)";
  if (spec.candidate_policies().empty()) return "every policy of the domain";
  return absl::StrJoin(spec.candidate_policies(), "\n");
}

std::string ScoresTable(const pb::JobResult& result) {
  Table table({"POLICY", "SIMILARITY(W)", "TRIALS", ""});
  for (const pb::CandidateScore& score : result.scores()) {
    table.AddRow({score.policy(), FormatGain(score.similarity()), absl::StrCat(score.trials()),
                  score.policy() == result.chosen_policy() ? "(chosen)" : ""});
  }
  std::ostringstream out;
  table.Print(out);
  std::string text = out.str();
  if (!text.empty() && text.back() == '\n') text.pop_back();
  return text;
}

// Each candidate's W with its 95 % interval and trials, the chosen marked.
std::string CandidatesTable(const pb::JobResult& result) {
  Table table({"POLICY", "W", "95% INTERVAL", "TRIALS", ""});
  for (const pb::CandidateReport& c : result.candidates()) {
    std::string note = c.chosen() ? "(chosen)" : "";
    if (c.dropped_after_round() > 0)
      note = absl::StrCat("dropped after round ", c.dropped_after_round());
    table.AddRow({c.policy(), FormatGain(c.w()),
                  absl::StrCat("[", FormatGain(c.w_low()), ", ", FormatGain(c.w_high()), "]"),
                  absl::StrCat(c.trials()), note});
  }
  std::ostringstream out;
  table.Print(out);
  std::string text = out.str();
  if (!text.empty() && text.back() == '\n') text.pop_back();
  return text;
}

std::string MethodName(pb::ReuseMethod method) {
  if (method == pb::REUSE_METHOD_UNSPECIFIED) return "table2";
  std::string name = pb::ReuseMethod_Name(method);
  if (name.empty())
    return absl::StrCat("METHOD_", static_cast<int>(method));  // From a newer server.
  return absl::AsciiStrToLower(absl::StripPrefix(name, "REUSE_METHOD_"));
}

void AddResult(Details& details, const pb::JobResult& result) {
  if (result.has_similarity_matrix()) {
    std::string table = FormatSimilarityTable(result.similarity_matrix());
    if (!table.empty() && table.back() == '\n') table.pop_back();
    details.Add("Similarity", table);
    return;
  }
  details.Add("Method", MethodName(result.method()));
  details.Add("Chosen policy", result.chosen_policy().empty() ? "none (learned from scratch)"
                                                              : result.chosen_policy());
  std::string not_stored = "not stored (--skip-library)";
  if (result.has_library_decision() &&
      !absl::StrContains(result.library_decision().reason(), "skip_library")) {
    not_stored =
        absl::StrCat("not stored (",
                     absl::AsciiStrToLower(absl::StripPrefix(
                         pb::LibraryRule_Name(result.library_decision().rule()), "LIBRARY_RULE_")),
                     ")");
  }
  details.Add("Learned policy",
              result.learned_policy().empty() ? not_stored : result.learned_policy());
  if (result.has_library_decision()) details.Add("Decision", result.library_decision().reason());
  details.Add("Average gain", FormatGain(result.average_gain()));
  details.Add("Test gain",
              absl::StrCat(FormatGain(result.test_gain()), " (greedy, ",
                           absl::StrFormat("%.1f", result.test_steps()), " steps on average)"));
  if (!result.candidates().empty()) {
    details.Add("Candidates", CandidatesTable(result));
  } else if (!result.scores().empty()) {
    details.Add("Scores", ScoresTable(result));  // A job of a server before issue 8.
  }
  if (result.new_policy().trials() > 0) {
    const pb::CandidateReport& self = result.new_policy();
    details.Add("New policy", absl::StrCat("W ", FormatGain(self.w()), " over ", self.trials(),
                                           " trials of its own"));
  }
}

}  // namespace

std::string ErrorText(const pb::Status& error) {
  const auto code = static_cast<grpc::StatusCode>(error.code());
  return absl::StrCat(StatusCodeName(code), ": ", error.message());
}

std::string StateName(pb::JobState state) {
  if (state == pb::JOB_STATE_UNSPECIFIED) return "UNKNOWN";
  std::string name = pb::JobState_Name(state);
  if (name.empty()) return absl::StrCat("STATE_", static_cast<int>(state));  // From a newer server.
  return std::string(absl::StripPrefix(name, "JOB_STATE_"));
}

std::string PhaseName(pb::Phase phase) {
  if (phase == pb::PHASE_UNSPECIFIED) return "-";
  std::string name = pb::Phase_Name(phase);
  if (name.empty()) return absl::StrCat("PHASE_", static_cast<int>(phase));
  return std::string(absl::StripPrefix(name, "PHASE_"));
}

void PrintJobsTable(std::ostream& out, const std::vector<pb::Job>& jobs) {
  Table table({"NAME", "STATE", "PHASE", "PROGRESS", "AVG-GAIN", "DOMAIN", "GOALS", "AGE"});
  for (const pb::Job& job : jobs) {
    table.AddRow({job.name(), StateName(job.state()), PhaseName(job.progress().phase()),
                  Progress(job.progress()), FormatGain(job.progress().average_gain()),
                  job.spec().domain(),
                  job.spec().has_similarity() ? std::string("(similarity matrix)")
                                              : FormatTask(job.spec().task()),
                  FormatAge(job.create_time())});
  }
  table.Print(out);
}

void PrintJobDetails(std::ostream& out, const pb::Job& job) {
  const pb::JobSpec& spec = job.spec();
  Details details;
  details.Add("Name", job.name());
  details.Add("State", StateName(job.state()));
  if (job.has_error()) details.Add("Error", ErrorText(job.error()));
  for (const std::string& warning : job.warnings()) details.Add("Warning", warning);
  details.Add("Domain", spec.domain());
  if (spec.has_similarity()) {
    details.Add("Kind", "similarity matrix");
    details.Add("Policies", Candidates(spec));
    details.Add("Measure", absl::StrCat(spec.similarity().trials().value(), " trials x ",
                                        spec.similarity().runs().value(), " runs per entry"));
  } else {
    details.Add("Goals", FormatTask(spec.task()));
    details.Add("Method", MethodName(spec.method()));
    details.Add("Candidates", Candidates(spec));
  }
  if (!spec.prior_similarity_job().empty()) {
    details.Add("Prior matrix", spec.prior_similarity_job());
  }
  if (!spec.prior_labels().empty()) details.Add("Prior labels", Labels(spec.prior_labels()));
  if (spec.has_prior()) details.Add("Prior", spec.prior().summary());
  if (!spec.has_similarity()) details.Add("Trials", Trials(spec));
  details.Add("Parameters", Parameters(spec));
  details.Add("Seed", spec.has_seed() ? absl::StrCat(spec.seed().value()) : "chosen by the server");
  if (!spec.has_similarity())
    details.Add("Library", spec.skip_library()
                               ? std::string("learned policy not stored")
                               : absl::StrCat("id=", OrDash(spec.policy_id()),
                                              "  display-name=", OrDash(spec.policy_display_name()),
                                              "  labels=", OrDash(Labels(spec.policy_labels()))));
  details.Add("Progress",
              absl::StrCat(Progress(job.progress()), "  ", PhaseName(job.progress().phase()),
                           "  average gain ", FormatGain(job.progress().average_gain())));
  details.Add("Created", FormatTimestamp(job.create_time()));
  if (job.has_start_time()) details.Add("Started", FormatTimestamp(job.start_time()));
  if (job.has_end_time()) details.Add("Ended", FormatTimestamp(job.end_time()));
  details.Add("Restarts", absl::StrCat(job.restarts()));
  details.Add("Last event", absl::StrCat(job.last_sequence()));
  if (job.has_result()) AddResult(details, job.result());
  details.Print(out);
}

void PrintJobOutcome(std::ostream& out, const pb::Job& job) {
  Details details;
  details.Add("Job", job.name());
  details.Add("State", StateName(job.state()));
  if (job.has_error()) details.Add("Error", ErrorText(job.error()));
  if (job.has_result()) AddResult(details, job.result());
  details.Print(out);
}

void PrintPoliciesTable(std::ostream& out, const std::vector<pb::Policy>& policies) {
  Table table({"NAME", "DOMAIN", "GOALS", "GAIN", "SOURCE", "LABELS", "AGE"});
  for (const pb::Policy& p : policies) {
    table.AddRow({p.name(), p.domain(), FormatTask(p.task()), FormatGain(p.measured_gain()),
                  p.provenance().job().empty() ? "imported" : p.provenance().job(),
                  OrDash(Labels(p.labels())), FormatAge(p.create_time())});
  }
  table.Print(out);
}

void PrintPolicyDetails(std::ostream& out, const pb::Policy& policy, const pb::Domain* domain) {
  Details details;
  details.Add("Name", policy.name());
  if (!policy.display_name().empty()) details.Add("Display name", policy.display_name());
  details.Add("Domain", policy.domain());
  details.Add("Goals", FormatTask(policy.task()));
  details.Add("Labels", OrDash(Labels(policy.labels())));
  details.Add("Measured gain", FormatGain(policy.measured_gain()));
  details.Add("States", absl::StrCat(policy.num_states()));
  details.Add("Checksum", absl::StrFormat("%08x", policy.checksum()));
  details.Add("Created", FormatTimestamp(policy.create_time()));
  const pb::Provenance& prov = policy.provenance();
  details.Add("Source", prov.job().empty() ? "imported" : prov.job());
  if (prov.has_parameters()) {
    const pb::LearningParameters& lp = prov.parameters();
    details.Add("Parameters",
                absl::StrCat("alpha=", lp.alpha(), "  gamma=", lp.gamma(), "  H=", lp.horizon(),
                             "  psi=", lp.psi(), "  upsilon=", lp.upsilon()));
  }
  if (!prov.job().empty()) details.Add("Seed", absl::StrCat(prov.seed()));
  if (!policy.greedy_actions().empty()) {
    const std::string map = domain != nullptr ? RenderGreedyMap(*domain, policy) : "";
    details.Add("Greedy policy", map.empty() ? policy.greedy_actions() : map);
  }
  details.Print(out);
}

void PrintDomainsTable(std::ostream& out, const std::vector<pb::Domain>& domains) {
  Table table({"NAME", "SIZE", "STATES", "BUILTIN", "AGE"});
  for (const pb::Domain& d : domains) {
    table.AddRow({d.name(), absl::StrCat(d.width(), "x", d.height()), absl::StrCat(d.num_states()),
                  d.builtin() ? "yes" : "no", FormatAge(d.create_time())});
  }
  table.Print(out);
}

void PrintDomainDetails(std::ostream& out, const pb::Domain& domain) {
  Details details;
  details.Add("Name", domain.name());
  details.Add("Size", absl::StrCat(domain.width(), " x ", domain.height()));
  details.Add("States", absl::StrCat(domain.num_states()));
  details.Add("Builtin", domain.builtin() ? "yes" : "no");
  details.Add("Created", FormatTimestamp(domain.create_time()));
  std::string map = domain.map_text();
  while (!map.empty() && map.back() == '\n') map.pop_back();
  details.Add("Map", map);
  details.Print(out);
}

std::string RenderGreedyMap(const pb::Domain& domain, const pb::Policy& policy) {
  const std::vector<absl::string_view> rows =
      absl::StrSplit(domain.map_text(), '\n', absl::SkipEmpty());
  const int width = domain.width();
  const std::string& actions = policy.greedy_actions();
  if (width <= 0 || static_cast<int>(rows.size()) != domain.height() ||
      actions.size() != static_cast<size_t>(width) * rows.size()) {
    return "";
  }
  std::string text;
  for (int y = 0; y < domain.height(); ++y) {
    if (static_cast<int>(rows[y].size()) != width) return "";
    for (int x = 0; x < width; ++x) {
      bool goal = false;
      for (const pb::Cell& c : policy.task().goals()) goal |= (c.x() == x && c.y() == y);
      char ch = '?';
      if (rows[y][x] == '#') {
        ch = '#';
      } else if (goal) {
        ch = 'G';
      } else {
        // States are numbered y * width + x (row-major over the whole map).
        switch (actions[static_cast<size_t>(y) * width + x]) {
          case 'N':
            ch = '^';
            break;
          case 'E':
            ch = '>';
            break;
          case 'S':
            ch = 'v';
            break;
          case 'W':
            ch = '<';
            break;
        }
      }
      text.push_back(ch);
    }
    if (y + 1 < domain.height()) text.push_back('\n');
  }
  return text;
}

}  // namespace prclient
