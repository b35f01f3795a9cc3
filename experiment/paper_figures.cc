#include "experiment/paper_figures.h"

#include <algorithm>
#include <utility>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "common/converged_policy.h"
#include "common/exploration.h"
#include "common/office.h"
#include "common/parallel.h"
#include "common/policy_reuse.h"
#include "common/random.h"
#include "experiment/method_figures.h"

namespace policy_reuse {
namespace {

// Past policies draw their seeds from streams far above those of the runs
// (2r and 2r + 1), so no run shares random numbers with them.
constexpr uint64_t kPastPolicyStream = uint64_t{1} << 40;

constexpr char kScratchEpsilonGreedy[] = "from scratch, ε-greedy";

std::string PastName(int i) { return absl::StrCat("Π", i); }
std::string PiReuseName(int i) { return absl::StrCat("π-reuse of ", PastName(i)); }
std::string PolicyReuseName(int selection, int reuse) {
  return absl::StrCat("Policy Reuse, K_s=", selection, ", K_r=", reuse);
}

MethodSpec Scratch(StrategyKind kind, std::string name) {
  MethodSpec m;
  m.name = std::move(name);
  m.strategy = PaperStrategy(kind);
  return m;
}

MethodSpec ScratchEpsilonGreedy() {
  return Scratch(StrategyKind::kEpsilonGreedy, kScratchEpsilonGreedy);
}

// Test curves have a point every test_every trials; with dense tests, bars
// at every point would bury the curves, so keep them about 100 trials apart.
double TestErrorBarEvery(int test_every) {
  return test_every >= 100 ? 0.0 : test_every * std::max(1, 100 / test_every);
}

Series LearningSeries(const MethodResult& r, size_t max_points = SIZE_MAX) {
  Series s;
  s.name = r.name;
  const size_t n = std::min(max_points, r.learning.mean.size());
  for (size_t k = 0; k < n; ++k) {
    s.x.push_back(static_cast<double>(k + 1));
    s.mean.push_back(r.learning.mean[k]);
    s.stddev.push_back(r.learning.stddev[k]);
  }
  return s;
}

Series TestSeries(const MethodResult& r, const Band& band) {
  Series s;
  s.name = r.name;
  s.x.assign(r.test_trials.begin(), r.test_trials.end());
  s.mean = band.mean;
  s.stddev = band.stddev;
  return s;
}

Panel LearningPanel(std::string title, const std::vector<const MethodResult*>& results) {
  Panel p;
  p.id = "a";
  p.title = std::move(title);
  p.x_label = "trial k";
  p.y_label = "average gain of the first k trials";
  p.error_bar_every = 100;
  for (const MethodResult* r : results) p.series.push_back(LearningSeries(*r));
  return p;
}

// The paper's panel (b), the greedy test gain, plus the test steps of the
// same tests as a CSV-only panel.
std::vector<Panel> TestPanels(const std::string& title,
                              const std::vector<const MethodResult*>& results,
                              const PaperOptions& options) {
  Panel gain;
  gain.id = "b";
  gain.title = title;
  gain.x_label = "learning trial at which Q was tested";
  gain.y_label = absl::StrCat("test gain (", options.test_trials, " greedy trials)");
  gain.error_bar_every = TestErrorBarEvery(options.test_every);
  Panel steps = gain;
  steps.id = "b-steps";
  steps.y_label = "test steps per trial";
  steps.plotted = options.plot_steps;
  for (const MethodResult* r : results) {
    gain.series.push_back(TestSeries(*r, r->test_gain));
    steps.series.push_back(TestSeries(*r, r->test_steps));
  }
  return {std::move(gain), std::move(steps)};
}

}  // namespace

LearningParams PaperLearningParams() {
  LearningParams params;
  params.alpha = 0.05;
  params.gamma = 0.95;
  params.horizon = 100;
  return params;
}

absl::Status ValidatePaperOptions(const PaperOptions& options) {
  if (options.runs < 1) {
    return absl::InvalidArgumentError(
        absl::StrCat("--runs is ", options.runs, "; it must be at least 1"));
  }
  if (options.trials < 1 || options.trials > kMaxTrials) {
    return absl::InvalidArgumentError(
        absl::StrCat("--trials is ", options.trials, "; it must be in [1, ", kMaxTrials, "]"));
  }
  if (options.threads < 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("--threads is ", options.threads, "; use 0 for one per core"));
  }
  if (options.test_every < 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("--test_every is ", options.test_every, "; use 0 for no tests"));
  }
  if (options.test_every > 0 && options.test_trials < 1) {
    return absl::InvalidArgumentError(
        absl::StrCat("--test_trials is ", options.test_trials, "; it must be at least 1"));
  }
  if (options.figures.empty()) return absl::InvalidArgumentError("--figures is empty");
  for (const int f : options.figures) {
    const bool methods = std::find(std::begin(kMethodFigureNumbers), std::end(kMethodFigureNumbers),
                                   f) != std::end(kMethodFigureNumbers);
    if (!methods && std::find(std::begin(kPaperFigureNumbers), std::end(kPaperFigureNumbers), f) ==
                        std::end(kPaperFigureNumbers)) {
      return absl::InvalidArgumentError(
          absl::StrCat("unknown figure ", f, "; the paper's experiments are figures ",
                       absl::StrJoin(kPaperFigureNumbers, ","), " and the reuse methods' figures ",
                       absl::StrJoin(kMethodFigureNumbers, ","),
                       f == 2 ? " (figure 2 is the map of the domain)" : ""));
    }
    if ((f == 6 || methods) && options.trials < kPaperSelectionTrials[1]) {
      return absl::InvalidArgumentError(absl::StrCat("figure ", f, " needs --trials of at least ",
                                                     kPaperSelectionTrials[1],
                                                     " (its largest K_s); got ", options.trials));
    }
  }
  return absl::OkStatus();
}

uint64_t PastPolicySeed(uint64_t seed, int i) {
  Rng rng = MakeRng(seed, kPastPolicyStream + static_cast<uint64_t>(i));
  return rng();
}

absl::StatusOr<std::vector<QTable>> LearnPastPolicies(uint64_t seed, int threads) {
  const std::vector<Task> tasks = OfficePastTasks();
  std::vector<Environment> envs;
  for (const Task& task : tasks) {
    auto env = Environment::Create(OfficeMap(), task);
    if (!env.ok()) return env.status();
    envs.push_back(*std::move(env));
  }
  std::vector<QTable> past(tasks.size());
  ParallelFor(static_cast<int>(tasks.size()), threads,
              [&](int i) { past[i] = LearnConvergedPolicy(envs[i], PastPolicySeed(seed, i + 1)); });
  return past;
}

std::vector<GreedyTest> TestPastPolicies(const std::vector<QTable>& past, uint64_t seed,
                                         int num_trials) {
  std::vector<GreedyTest> tests;
  for (int i = 1; i <= static_cast<int>(past.size()); ++i) {
    Environment env = *Environment::Create(OfficeMap(), OfficePastTask(i));
    Rng rng = MakeRng(seed, kPastPolicyStream + 100 + static_cast<uint64_t>(i));
    tests.push_back(TestGreedy(env, past[i - 1], PaperLearningParams(), num_trials, rng));
  }
  return tests;
}

Figure MakeFigure1(int horizon, double psi, double upsilon) {
  Figure figure;
  figure.number = 1;
  figure.title = "π-reuse probabilities along a trial";
  Panel p;
  p.id = "a";
  p.title = absl::StrCat("Figure 1: π-reuse along a trial (H=", horizon, ", ψ=", psi,
                         ", υ=", upsilon, ")");
  p.x_label = "step h of the trial";
  p.y_label = "probability";
  p.show_error_bars = false;
  Series past, greedy, random;
  past.name = "follow the past policy";
  greedy.name = "greedy on the new policy";
  random.name = "random action";
  for (int h = 1; h <= horizon; ++h) {
    const PiReuseProbabilities prob = PiReuseProbabilitiesAt(psi, upsilon, h);
    for (Series* s : {&past, &greedy, &random}) {
      s->x.push_back(h);
      s->stddev.push_back(0);
    }
    past.mean.push_back(prob.past);
    greedy.mean.push_back(prob.greedy);
    random.mean.push_back(prob.random);
  }
  p.series = {std::move(past), std::move(greedy), std::move(random)};
  figure.panels.push_back(std::move(p));
  return figure;
}

PaperFigures::PaperFigures(PaperOptions options, std::vector<QTable> past)
    : options_(std::move(options)),
      past_(std::move(past)),
      env_(*Environment::Create(OfficeMap(), OfficeTaskOmega())) {}

ExperimentOptions PaperFigures::ExperimentOptionsFor() const {
  ExperimentOptions e;
  e.runs = options_.runs;
  e.trials = options_.trials;
  e.learning = PaperLearningParams();
  e.seed = options_.seed;
  e.threads = options_.threads;
  e.test_every = options_.test_every;
  e.test_trials = options_.test_trials;
  return e;
}

absl::StatusOr<std::vector<const MethodResult*>> PaperFigures::Compute(
    const std::vector<MethodSpec>& methods) {
  std::vector<MethodSpec> missing;
  for (const MethodSpec& m : methods) {
    if (!cache_.contains(m.name)) missing.push_back(m);
  }
  if (!missing.empty()) {
    // One batch, so the runs of all missing methods share the thread pool.
    auto results = RunExperiment(env_, missing, ExperimentOptionsFor());
    if (!results.ok()) return results.status();
    for (MethodResult& r : *results) {
      auto owned = std::make_unique<MethodResult>(std::move(r));
      order_.push_back(owned.get());
      cache_[owned->name] = std::move(owned);
    }
  }
  std::vector<const MethodResult*> out;
  out.reserve(methods.size());
  for (const MethodSpec& m : methods) out.push_back(cache_.at(m.name).get());
  return out;
}

std::vector<const MethodResult*> PaperFigures::Results() const { return order_; }

absl::StatusOr<Figure> PaperFigures::Run(int number) {
  switch (number) {
    case 1:
      return MakeFigure1(PaperLearningParams().horizon, kPaperPsi, kPaperUpsilon);
    case 3:
      return Figure3();
    case 4:
      return Figure4();
    case 5:
      return Figure5();
    case 6:
      return Figure6();
    case 7:
    case 8:
      return MethodsFigure(number);
  }
  return absl::InvalidArgumentError(absl::StrCat("unknown figure ", number));
}

absl::StatusOr<Figure> PaperFigures::Figure3() {
  auto results =
      Compute({Scratch(StrategyKind::kRandom, "from scratch, random"),
               Scratch(StrategyKind::kGreedy, "from scratch, greedy"), ScratchEpsilonGreedy(),
               Scratch(StrategyKind::kBoltzmann, "from scratch, Boltzmann")});
  if (!results.ok()) return results.status();
  Figure figure;
  figure.number = 3;
  figure.title = "learning from scratch";
  figure.panels.push_back(LearningPanel("Figure 3(a): learning from scratch", *results));
  if (options_.test_every > 0) {
    for (Panel& p :
         TestPanels("Figure 3(b): greedy test, learning from scratch", *results, options_)) {
      figure.panels.push_back(std::move(p));
    }
  }
  return figure;
}

absl::StatusOr<Figure> PaperFigures::Figure4() {
  std::vector<MethodSpec> methods;
  for (int i = 1; i <= static_cast<int>(past_.size()); ++i) {
    MethodSpec m;
    m.name = PiReuseName(i);
    m.strategy = PaperStrategy(StrategyKind::kPiReuse);
    m.strategy.psi = kPaperPsi;
    m.strategy.upsilon = kPaperUpsilon;
    m.past = &past_[i - 1];
    methods.push_back(std::move(m));
  }
  methods.push_back(ScratchEpsilonGreedy());
  auto results = Compute(methods);
  if (!results.ok()) return results.status();
  Figure figure;
  figure.number = 4;
  figure.title = "π-reuse of each past policy";
  figure.panels.push_back(LearningPanel("Figure 4(a): π-reuse of past policies", *results));
  if (options_.test_every > 0) {
    for (Panel& p :
         TestPanels("Figure 4(b): greedy test, π-reuse of past policies", *results, options_)) {
      figure.panels.push_back(std::move(p));
    }
  }
  return figure;
}

absl::StatusOr<Figure> PaperFigures::Figure5() {
  auto four = Figure4();  // Cached: computes nothing when Figure 4 already ran.
  if (!four.ok()) return four.status();
  Figure figure;
  figure.number = 5;
  figure.title = "similarity among policies: the first 100 trials of Figure 4(a)";
  Panel p = four->panels.front();
  p.title = "Figure 5: first 100 trials of Figure 4(a)";
  p.error_bar_every = 5;
  for (Series& s : p.series) {
    const size_t n = std::min<size_t>(100, s.x.size());
    s.x.resize(n);
    s.mean.resize(n);
    s.stddev.resize(n);
  }
  figure.panels.push_back(std::move(p));
  return figure;
}

absl::StatusOr<Figure> PaperFigures::Figure6() {
  std::vector<MethodSpec> methods;
  std::vector<const QTable*> candidates;
  for (const QTable& q : past_) candidates.push_back(&q);
  for (const int selection : kPaperSelectionTrials) {
    MethodSpec m;
    m.kind = MethodSpec::Kind::kPolicyReuse;
    m.candidates = candidates;
    m.reuse.psi = kPaperPsi;
    m.reuse.upsilon = kPaperUpsilon;
    m.reuse.selection_trials = selection;
    m.reuse.reuse_trials = options_.trials - selection;
    m.name = PolicyReuseName(selection, m.reuse.reuse_trials);
    methods.push_back(std::move(m));
  }
  methods.push_back(ScratchEpsilonGreedy());
  auto results = Compute(methods);
  if (!results.ok()) return results.status();
  Figure figure;
  figure.number = 6;
  figure.title = "the Policy Reuse algorithm";
  figure.panels.push_back(LearningPanel("Figure 6: Policy Reuse", *results));
  for (const MethodResult* r : *results) {
    if (r->chosen.empty()) continue;
    std::vector<int> count(past_.size(), 0);
    std::vector<std::string> per_run;
    for (const int c : r->chosen) {
      per_run.push_back(c >= 0 ? PastName(c + 1) : "none");
      if (c >= 0) ++count[c];
    }
    std::vector<std::string> tally;
    for (size_t i = 0; i < count.size(); ++i) {
      if (count[i] > 0) tally.push_back(absl::StrCat(PastName(i + 1), " in ", count[i]));
    }
    figure.notes.push_back(absl::StrCat(r->name, ": chose ", absl::StrJoin(tally, ", "), " of ",
                                        r->chosen.size(),
                                        " runs (by run: ", absl::StrJoin(per_run, " "), ")"));
  }
  return figure;
}

absl::StatusOr<Figure> PaperFigures::MethodsFigure(int number) {
  const MethodFigureDomain domain = MethodFigureDomainFor(number);
  MethodFigureOptions o;
  o.runs = options_.runs;
  o.seed = options_.seed;
  o.threads = options_.threads;
  o.trials = options_.trials;
  o.test_every = options_.test_every;
  o.test_trials = options_.test_trials;
  o.relearn_library = options_.relearn_library;
  // Figure 7's library is Pi_1..Pi_4 of the paper figures.
  std::vector<QTable> library;
  if (!o.relearn_library) {
    if (number == 7) {
      library = past_;
    } else {
      std::vector<uint64_t> seeds;
      seeds.reserve(domain.past.size());
      for (int i = 0; i < static_cast<int>(domain.past.size()); ++i) {
        seeds.push_back(LibrarySeed(options_.seed, number, -1, i));
      }
      library = LearnLibrary(domain, seeds, options_.threads);
    }
  }
  auto made = MakeMethodFigure(domain, o, library);
  if (!made.ok()) return made.status();
  for (std::unique_ptr<MethodResult>& r : made->results) {
    order_.push_back(r.get());
    method_figure_results_.push_back(std::move(r));
  }
  return std::move(made->figure);
}

}  // namespace policy_reuse
