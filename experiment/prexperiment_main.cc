// prexperiment: reproduces the experiments of Fernández & Veloso,
// "Exploration and Policy Reuse", on the built-in office domain, writing one
// CSV per figure, one SVG per figure panel and a summary table (summary.md)
// into --out.
//
//   prexperiment --runs=10 --seed=1 --out=out/figures --figures=1,3,4,5,6
#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "absl/flags/flag.h"
#include "absl/flags/parse.h"
#include "absl/flags/usage.h"
#include "absl/status/status.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "common/parallel.h"
#include "experiment/csv.h"
#include "experiment/file_util.h"
#include "experiment/gain_table.h"
#include "experiment/paper_figures.h"
#include "experiment/svg_plot.h"

ABSL_FLAG(int, runs, 10, "independent runs per method (the paper uses 10)");
ABSL_FLAG(uint64_t, seed, 1, "seed of all randomness; equal seeds give identical output");
ABSL_FLAG(int, threads, 0, "worker threads; 0 means one per core");
ABSL_FLAG(std::string, out, "out/figures", "folder for the CSV, SVG and summary.md files");
ABSL_FLAG(
    std::vector<std::string>, figures, std::vector<std::string>({"1", "3", "4", "5", "6"}),
    "comma-separated figure numbers to reproduce, from 1,3,4,5,6 (the paper) and 7,8 (the reuse "
    "methods compared)");
ABSL_FLAG(int, trials, 2000, "learning trials K per run");
ABSL_FLAG(int, test_every, 100, "test the learned Q table every this many trials (0: never)");
ABSL_FLAG(int, test_trials, 1000, "greedy trials per test");
ABSL_FLAG(bool, relearn_library, false,
          "figures 7 and 8: re-learn the past policies for every run, so the spread over runs "
          "includes the library's");
ABSL_FLAG(bool, plot_steps, false,
          "also draw the greedy test steps of figures 3 and 4 as SVGs (figure3b-steps.svg, ...)");

namespace policy_reuse {
namespace {

using Clock = std::chrono::steady_clock;

double SecondsSince(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

absl::StatusOr<std::vector<int>> ParseFigures(const std::vector<std::string>& names) {
  std::vector<int> figures;
  for (const std::string& name : names) {
    int f = 0;
    if (!absl::SimpleAtoi(name, &f)) {
      return absl::InvalidArgumentError(
          absl::StrCat("--figures: '", name, "' is not a figure number"));
    }
    if (std::find(figures.begin(), figures.end(), f) == figures.end()) figures.push_back(f);
  }
  // Ascending, so output always comes in the paper's order.
  std::sort(figures.begin(), figures.end());
  return figures;
}

std::string SvgFileName(const Figure& figure, const Panel& panel, int plotted_panels) {
  return plotted_panels == 1 ? absl::StrCat("figure", figure.number, ".svg")
                             : absl::StrCat("figure", figure.number, panel.id, ".svg");
}

// Writes the figure's CSV and SVGs; returns the file names.
absl::StatusOr<std::vector<std::string>> WriteFigure(const Figure& figure, const std::string& dir) {
  std::vector<std::string> files;
  const std::string csv = absl::StrCat("figure", figure.number, ".csv");
  if (auto s = WriteTextFile((std::filesystem::path(dir) / csv).string(), FigureToCsv(figure));
      !s.ok()) {
    return s;
  }
  files.push_back(csv);
  const int plotted = static_cast<int>(std::count_if(figure.panels.begin(), figure.panels.end(),
                                                     [](const Panel& p) { return p.plotted; }));
  for (const Panel& panel : figure.panels) {
    if (!panel.plotted) continue;
    const std::string svg = SvgFileName(figure, panel, plotted);
    if (auto s = WriteTextFile((std::filesystem::path(dir) / svg).string(), RenderPanelSvg(panel));
        !s.ok()) {
      return s;
    }
    files.push_back(svg);
  }
  return files;
}

std::string CommandLine(const PaperOptions& o, const std::string& out) {
  return absl::StrCat("prexperiment --runs=", o.runs, " --seed=", o.seed, " --trials=", o.trials,
                      " --test_every=", o.test_every, " --test_trials=", o.test_trials,
                      " --figures=", absl::StrJoin(o.figures, ","),
                      o.relearn_library ? " --relearn_library" : "",
                      o.plot_steps ? " --plot_steps" : "", " --out=", out);
}

int Fail(const absl::Status& status) {
  std::fprintf(stderr, "prexperiment: %s\n", std::string(status.message()).c_str());
  return status.code() == absl::StatusCode::kInvalidArgument ? 2 : 1;
}

int Main(int argc, char** argv) {
  absl::SetProgramUsageMessage(
      "Reproduces the figures of Fernandez & Veloso, \"Exploration and Policy Reuse\", on the "
      "built-in office domain, and compares the reuse methods of docs/methods.md.\nUsage: "
      "prexperiment [--runs=10] [--seed=1] [--threads=0] "
      "[--out=out/figures] [--figures=1,3,4,5,6] [--trials=2000] [--test_every=100] "
      "[--test_trials=1000] [--relearn_library] [--plot_steps]\nFigures 7 and 8 compare the reuse "
      "methods (table2, prq, bandit, scratch) on office and office-2006.");
  const std::vector<char*> args = absl::ParseCommandLine(argc, argv);
  if (args.size() > 1) {
    return Fail(absl::InvalidArgumentError(
        absl::StrCat("unexpected argument '", args[1], "'; all options are --flags")));
  }
  PaperOptions options;
  options.runs = absl::GetFlag(FLAGS_runs);
  options.seed = absl::GetFlag(FLAGS_seed);
  options.threads = absl::GetFlag(FLAGS_threads);
  options.trials = absl::GetFlag(FLAGS_trials);
  options.test_every = absl::GetFlag(FLAGS_test_every);
  options.test_trials = absl::GetFlag(FLAGS_test_trials);
  options.relearn_library = absl::GetFlag(FLAGS_relearn_library);
  options.plot_steps = absl::GetFlag(FLAGS_plot_steps);
  auto figures = ParseFigures(absl::GetFlag(FLAGS_figures));
  if (!figures.ok()) return Fail(figures.status());
  options.figures = *figures;
  if (auto s = ValidatePaperOptions(options); !s.ok()) return Fail(s);
  const std::string out = absl::GetFlag(FLAGS_out);
  if (auto s = PrepareOutputDirectory(out); !s.ok()) return Fail(s);

  const Clock::time_point start = Clock::now();
  const int threads = options.threads > 0 ? options.threads : DefaultThreadCount();
  std::printf("prexperiment: figures %s, %d runs, K=%d trials, seed %llu, %d threads -> %s\n",
              absl::StrJoin(options.figures, ",").c_str(), options.runs, options.trials,
              static_cast<unsigned long long>(options.seed), threads, out.c_str());

  const bool needs_past = std::any_of(options.figures.begin(), options.figures.end(), [&](int f) {
    return (f >= 4 && f <= 6) || (f == 7 && !options.relearn_library);
  });
  std::vector<QTable> past;
  std::string past_summary;
  if (needs_past) {
    const Clock::time_point t = Clock::now();
    auto learned = LearnPastPolicies(options.seed, options.threads);
    if (!learned.ok()) return Fail(learned.status());
    past = *std::move(learned);
    std::vector<std::string> gains;
    const std::vector<GreedyTest> tests = TestPastPolicies(past, options.seed);
    for (size_t i = 0; i < tests.size(); ++i) {
      gains.push_back(absl::StrFormat("Π%d %.3f", i + 1, tests[i].mean_gain));
    }
    past_summary = absl::StrCat("greedy gain on its own task: ", absl::StrJoin(gains, ", "));
    std::printf("past policies Π1..Π4 learned in %.2f s (%s)\n", SecondsSince(t),
                past_summary.c_str());
  }

  PaperFigures paper(options, std::move(past));
  std::vector<std::string> notes;
  std::vector<std::string> all_files;
  for (const int number : options.figures) {
    const Clock::time_point t = Clock::now();
    auto figure = paper.Run(number);
    if (!figure.ok()) return Fail(figure.status());
    const double seconds = SecondsSince(t);
    auto files = WriteFigure(*figure, out);
    if (!files.ok()) return Fail(files.status());
    std::printf("figure %d (%s): %.2f s -> %s\n", number, figure->title.c_str(), seconds,
                absl::StrJoin(*files, ", ").c_str());
    for (const std::string& note : figure->notes) {
      std::printf("  %s\n", note.c_str());
      notes.push_back(note);
    }
    all_files.insert(all_files.end(), files->begin(), files->end());
  }

  std::string summary = absl::StrCat(
      "# Reproduced results\n\n", "Generated by `", CommandLine(options, out), "` in ",
      absl::StrFormat("%.1f", SecondsSince(start)), " s on ", threads,
      " threads. Office domain, new task Ω with its goal at (12, 15); Q-learning with α = 0.05, "
      "γ = 0.95, H = 100; π-reuse with ψ = 1, υ = 0.95. From scratch (section 5.3), ε-greedy "
      "acts greedily with probability 0 + 0.0005 per trial and Boltzmann has τ = 0 + 5 per "
      "trial.",
      std::find(options.figures.begin(), options.figures.end(), 8) != options.figures.end()
          ? " Figure 8 (names prefixed office-2006): the office-2006 domain, Ω at (15, 2), past "
            "tasks at (3, 2), (3, 18), (20, 18) and (20, 2)."
          : "",
      "\n\n");
  const std::vector<const MethodResult*> results = paper.Results();
  if (!results.empty()) {
    const GainTable table = MakeGainTable(results, GainTableCheckpoints(options.trials));
    const std::string formatted = FormatGainTable(table);
    std::printf("\nrunning average gain over the first N trials (mean ± std over %d runs):\n%s",
                options.runs, formatted.c_str());
    absl::StrAppend(&summary,
                    "Running average gain over the first N trials, mean ± standard "
                    "deviation over ",
                    options.runs, " runs:\n\n", formatted, "\n");
  }
  if (!notes.empty()) {
    const bool methods =
        std::any_of(options.figures.begin(), options.figures.end(), [](int f) { return f >= 7; });
    absl::StrAppend(&summary, methods
                                  ? "Candidates chosen (table2, bandit) or of highest W (prq):\n\n"
                                  : "Candidates chosen by Policy Reuse (Figure 6):\n\n");
    for (const std::string& note : notes) absl::StrAppend(&summary, "- ", note, "\n");
    absl::StrAppend(&summary, "\n");
  }
  if (!past_summary.empty()) {
    absl::StrAppend(&summary, "Past policies Π1..Π4 (learned to convergence on Ω1..Ω4), ",
                    past_summary, ".\n\n");
  }
  absl::StrAppend(&summary, "Files: ", absl::StrJoin(all_files, ", "), ".\n");
  if (auto s = WriteTextFile((std::filesystem::path(out) / "summary.md").string(), summary);
      !s.ok()) {
    return Fail(s);
  }
  std::printf("\nwrote %s/summary.md; total %.2f s\n", out.c_str(), SecondsSince(start));
  return 0;
}

}  // namespace
}  // namespace policy_reuse

int main(int argc, char** argv) { return policy_reuse::Main(argc, argv); }
