#include "experiment/method_figures.h"

#include <algorithm>
#include <cstdlib>
#include <utility>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "common/converged_policy.h"
#include "common/environment.h"
#include "common/office.h"
#include "common/office_2006.h"
#include "common/parallel.h"
#include "common/random.h"
#include "common/reuse_method.h"

namespace policy_reuse {
namespace {

// Far above the paper figures' streams (runs: 2r, 2r + 1; Pi_1..Pi_4:
// 2^40 + i).
constexpr uint64_t kLibraryStream = uint64_t{1} << 41;

constexpr int kBanditSelectionTrials = 100;

std::string PastName(int i) { return absl::StrCat("Π", i + 1); }

Series MakeSeries(const std::string& name, const std::vector<int>& x, const Band& band) {
  Series s;
  s.name = name;
  s.x.assign(x.begin(), x.end());
  s.mean = band.mean;
  s.stddev = band.stddev;
  return s;
}

// "Π4 in 8, Π1 in 2 of 10 runs".
std::string Tally(const std::vector<int>& picks, int num_past) {
  std::vector<int> count(num_past, 0);
  int none = 0;
  for (const int c : picks) {
    if (c >= 0 && c < num_past) {
      ++count[c];
    } else {
      ++none;
    }
  }
  std::vector<int> order(num_past);
  for (int i = 0; i < num_past; ++i) order[i] = i;
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return count[a] > count[b]; });
  std::vector<std::string> parts;
  for (const int i : order) {
    if (count[i] > 0) parts.push_back(absl::StrCat(PastName(i), " in ", count[i]));
  }
  if (none > 0) parts.push_back(absl::StrCat("none in ", none));
  return absl::StrCat(absl::StrJoin(parts, ", "), " of ", picks.size(), " runs");
}

}  // namespace

MethodFigureDomain MethodFigureDomainFor(int number) {
  MethodFigureDomain d;
  d.number = number;
  if (number == 8) {
    d.name = "office-2006";
    d.map = &Office2006Map();
    d.omega = Office2006TaskOmega();
    d.past = Office2006PastTasks();
  } else {
    d.name = "office";
    d.map = &OfficeMap();
    d.omega = OfficeTaskOmega();
    d.past = OfficePastTasks();
  }
  return d;
}

uint64_t LibrarySeed(uint64_t seed, int number, int run, int i) {
  const uint64_t stream = kLibraryStream + static_cast<uint64_t>(number) * (uint64_t{1} << 32) +
                          static_cast<uint64_t>(run + 1) * 64 + static_cast<uint64_t>(i);
  Rng rng = MakeRng(seed, stream);
  return rng();
}

std::vector<QTable> LearnLibrary(const MethodFigureDomain& domain,
                                 const std::vector<uint64_t>& seeds, int threads) {
  std::vector<QTable> library(domain.past.size());
  ParallelFor(static_cast<int>(library.size()), threads, [&](int i) {
    const Environment env = *Environment::Create(*domain.map, domain.past[i]);
    library[i] = LearnConvergedPolicy(env, seeds[i]);
  });
  return library;
}

absl::StatusOr<MethodFigure> MakeMethodFigure(const MethodFigureDomain& domain,
                                              const MethodFigureOptions& options,
                                              const std::vector<QTable>& shared_library) {
  auto env = Environment::Create(*domain.map, domain.omega);
  if (!env.ok()) return env.status();
  const int num_past = static_cast<int>(domain.past.size());

  // Per-run libraries: runs x past policies, learned in one parallel batch.
  std::vector<QTable> per_run;
  if (options.relearn_library) {
    per_run.resize(static_cast<size_t>(options.runs) * num_past);
    ParallelFor(static_cast<int>(per_run.size()), options.threads, [&](int k) {
      const int run = k / num_past;
      const int i = k % num_past;
      const Environment past_env = *Environment::Create(*domain.map, domain.past[i]);
      per_run[k] = LearnConvergedPolicy(past_env, LibrarySeed(options.seed, domain.number, run, i));
    });
  } else if (static_cast<int>(shared_library.size()) != num_past) {
    return absl::InvalidArgumentError(
        absl::StrCat("figure ", domain.number, " needs ", num_past, " past policies"));
  }
  std::vector<const QTable*> shared;
  shared.reserve(shared_library.size());
  for (const QTable& q : shared_library) shared.push_back(&q);
  std::vector<std::vector<const QTable*>> libraries;
  if (options.relearn_library) {
    libraries.reserve(options.runs);
    for (int run = 0; run < options.runs; ++run) {
      std::vector<const QTable*> lib;
      lib.reserve(num_past);
      for (int i = 0; i < num_past; ++i) lib.push_back(&per_run[run * num_past + i]);
      libraries.push_back(std::move(lib));
    }
  }

  const std::string prefix = domain.number == 7 ? "" : absl::StrCat(domain.name, ": ");
  std::vector<MethodSpec> methods;
  auto add = [&](const std::string& name, MethodKind kind, int selection) {
    MethodSpec m;
    m.name = absl::StrCat(prefix, name);
    m.kind = MethodSpec::Kind::kMethod;
    m.method.kind = kind;
    m.method.selection_trials = selection;
    m.method.reuse_trials = options.trials - selection;
    m.candidates = shared;
    m.candidates_per_run = libraries;
    methods.push_back(std::move(m));
  };
  for (const int ks : {100, 400}) {
    add(absl::StrCat("table2, K_s=", ks, ", K_r=", options.trials - ks), MethodKind::kTable2, ks);
  }
  add("prq", MethodKind::kPrq, MethodConfig{}.selection_trials);
  add(absl::StrCat("bandit, K_s=", kBanditSelectionTrials), MethodKind::kBandit,
      kBanditSelectionTrials);
  add("scratch, ε-greedy", MethodKind::kScratch, MethodConfig{}.selection_trials);

  ExperimentOptions e;
  e.runs = options.runs;
  e.trials = options.trials;
  e.seed = options.seed;
  e.threads = options.threads;
  e.test_every = options.test_every;
  e.test_trials = options.test_trials;
  auto results = RunExperiment(*env, methods, e);
  if (!results.ok()) return results.status();

  MethodFigure out;
  Figure& figure = out.figure;
  figure.number = domain.number;
  figure.title = absl::StrCat("reuse methods compared on ", domain.name);
  const std::string where =
      absl::StrCat(domain.name, ", Ω (", domain.omega.goals[0].x, ", ", domain.omega.goals[0].y,
                   ")", options.relearn_library ? ", library re-learned per run" : "");
  Panel learning;
  learning.id = "a";
  learning.title = absl::StrCat("Figure ", domain.number, "(a): reuse methods, ", where);
  learning.x_label = "trial k";
  learning.y_label = "average gain of the first k trials";
  learning.error_bar_every = 100;
  Panel gain;
  gain.id = "b";
  gain.title = absl::StrCat("Figure ", domain.number, "(b): greedy test, ", where);
  gain.x_label = "learning trial at which Q was tested";
  gain.y_label = absl::StrCat("test gain (", options.test_trials, " greedy trials)");
  gain.error_bar_every = options.test_every >= 100 ? 0.0 : 100;
  Panel steps = gain;
  steps.id = "b-steps";
  steps.title = absl::StrCat("Figure ", domain.number, "(b): greedy test steps, ", where);
  steps.y_label = "test steps per trial (H = 100 when the goal is missed)";
  for (size_t j = 0; j < results->size(); ++j) {
    MethodResult& r = (*results)[j];
    std::vector<int> x(r.learning.mean.size());
    for (size_t k = 0; k < x.size(); ++k) x[k] = static_cast<int>(k + 1);
    learning.series.push_back(MakeSeries(r.name, x, r.learning));
    gain.series.push_back(MakeSeries(r.name, r.test_trials, r.test_gain));
    steps.series.push_back(MakeSeries(r.name, r.test_trials, r.test_steps));
    const MethodKind kind = methods[j].method.kind;
    if (!r.chosen.empty() && kind != MethodKind::kScratch) {
      const bool highest = kind == MethodKind::kPrq;
      figure.notes.push_back(absl::StrCat(r.name, highest ? ": highest W on " : ": chose ",
                                          Tally(r.chosen, num_past)));
    }
    out.results.push_back(std::make_unique<MethodResult>(std::move(r)));
  }
  figure.panels.push_back(std::move(learning));
  if (options.test_every > 0) {
    figure.panels.push_back(std::move(gain));
    figure.panels.push_back(std::move(steps));
  }
  return out;
}

}  // namespace policy_reuse
