#include "client/progress.h"

#include <algorithm>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "client/describe.h"
#include "client/output.h"

namespace prclient {
namespace {

namespace pb = ::policyreuse::v1;

constexpr int kBarWidth = 24;
// Erases from the cursor to the end of the line, so a shorter redraw
// leaves nothing of a longer one behind.
constexpr char kClearToEol[] = "\x1b[K";

std::string Bar(int done, int total) {
  const int filled = std::clamp(done * kBarWidth / total, 0, kBarWidth);
  return absl::StrCat("[", std::string(filled, '#'), std::string(kBarWidth - filled, '.'), "]");
}

}  // namespace

ProgressDisplay::ProgressDisplay(std::ostream& out, Options options)
    : out_(out), options_(options) {}

void ProgressDisplay::OnEvent(const pb::JobEvent& event) {
  switch (event.kind_case()) {
    case pb::JobEvent::kStateChange: {
      const pb::StateChange& change = event.state_change();
      std::string line = absl::StrCat(event.job(), ": ", StateName(change.state()));
      if (!change.reason().empty()) absl::StrAppend(&line, " (", change.reason(), ")");
      // The job is over: leave the final progress line above the verdict.
      if (change.state() == pb::JOB_STATE_SUCCEEDED || change.state() == pb::JOB_STATE_FAILED ||
          change.state() == pb::JOB_STATE_CANCELLED) {
        Finish();
      }
      Note(line);
      break;
    }
    case pb::JobEvent::kTrial:
      OnTrial(event.trial());
      break;
    case pb::JobEvent::kCandidateScored: {
      const pb::CandidateScore& score = event.candidate_scored();
      Note(absl::StrCat("candidate ", score.policy(), "  W=", FormatGain(score.similarity()), "  (",
                        score.trials(), " trials)"));
      break;
    }
    case pb::JobEvent::kSelected:
      Note(absl::StrCat("selected ", event.selected().policy(),
                        "  W=", FormatGain(event.selected().similarity())));
      break;
    case pb::JobEvent::kSimilarityEntry:
      OnSimilarityEntry(event.similarity_entry());
      break;
    case pb::JobEvent::kCompleted:
    case pb::JobEvent::KIND_NOT_SET:
      // The outcome is printed from the final Job; unknown kinds are
      // events newer than this client and safe to skip.
      break;
  }
}

void ProgressDisplay::OnTrial(const pb::TrialEvent& trial) {
  const bool changed = trial.phase() != phase_ || trial.candidate_policy() != candidate_;
  phase_ = trial.phase();
  candidate_ = trial.candidate_policy();
  const bool last = options_.trials_total > 0 && trial.trial() >= options_.trials_total;
  if (!options_.live) {
    if (changed || last ||
        (options_.plain_every > 0 && trial.trial() % options_.plain_every == 0)) {
      out_ << StatusLine(trial) << '\n' << std::flush;
    }
    return;
  }
  const auto now = std::chrono::steady_clock::now();
  if (!changed && !last && now - last_redraw_ < options_.redraw_interval) {
    // Remembered so that a Note() redraws the freshest state.
    last_line_ = StatusLine(trial);
    return;
  }
  last_redraw_ = now;
  last_line_ = StatusLine(trial);
  out_ << '\r' << last_line_ << kClearToEol << std::flush;
  live_line_shown_ = true;
}

void ProgressDisplay::OnSimilarityEntry(const pb::SimilarityEntry& entry) {
  const int total = std::max(1, entry.entries_total());
  std::string line = absl::StrCat(
      "entry ", entry.entries_done(), "/", total, "  W(", entry.policy(), ", task of ",
      entry.task_policy(), ") = ", FormatGain(entry.mean()), " ± ", FormatGain(entry.stddev()));
  if (!options_.live) {
    // A line per entry for a small matrix; about 32 lines for a large one.
    const int every = std::max(1, total / 32);
    if (total <= 64 || entry.entries_done() % every == 0 || entry.entries_done() == total) {
      out_ << line << '\n' << std::flush;
    }
    return;
  }
  last_line_ =
      absl::StrCat(Bar(entry.entries_done(), total), " ",
                   absl::StrFormat("%3d%%", entry.entries_done() * 100 / total), "  ", line);
  const auto now = std::chrono::steady_clock::now();
  if (entry.entries_done() < total && now - last_redraw_ < options_.redraw_interval) return;
  last_redraw_ = now;
  out_ << '\r' << last_line_ << kClearToEol << std::flush;
  live_line_shown_ = true;
}

std::string ProgressDisplay::StatusLine(const pb::TrialEvent& trial) const {
  std::string line;
  const int total = options_.trials_total;
  if (options_.live && total > 0) {
    absl::StrAppend(&line, Bar(trial.trial(), total), " ",
                    absl::StrFormat("%3d%%", std::clamp(trial.trial() * 100 / total, 0, 100)),
                    "  ");
  } else if (!options_.live) {
    line = "trial ";
  }
  absl::StrAppend(&line, trial.trial());
  if (total > 0) absl::StrAppend(&line, "/", total);
  absl::StrAppend(&line, "  ", PhaseName(trial.phase()));
  if (!trial.candidate_policy().empty()) absl::StrAppend(&line, "  ", trial.candidate_policy());
  absl::StrAppend(&line, "  gain ", FormatGain(trial.gain()), "  avg ",
                  FormatGain(trial.average_gain()));
  if (trial.has_choice()) absl::StrAppend(&line, "  ", ChoiceSummary(trial.choice()));
  return line;
}

std::string ChoiceSummary(const pb::PolicyChoice& choice) {
  // The live policies, most probable first, at most kShown of them.
  constexpr size_t kShown = 4;
  const int n = choice.w_size() - 1;  // Pi_Omega's number.
  std::vector<int> live(choice.live().begin(), choice.live().end());
  const auto p = [&](int j) {
    return j >= 0 && j < choice.probabilities_size() ? choice.probabilities(j) : 0.0;
  };
  std::stable_sort(live.begin(), live.end(), [&](int a, int b) { return p(a) > p(b); });
  std::string out;
  if (choice.has_tau()) absl::StrAppend(&out, absl::StrFormat("tau %.2f  ", choice.tau().value()));
  absl::StrAppend(&out, "[");
  for (size_t k = 0; k < live.size() && k < kShown; ++k) {
    const int j = live[k];
    const double w = j >= 0 && j < choice.w_size() ? choice.w(j) : 0.0;
    absl::StrAppend(&out, k > 0 ? ", " : "", j == n ? "new" : absl::StrCat("#", j + 1), " W ",
                    absl::StrFormat("%.3f", w), " p ", absl::StrFormat("%.2f", p(j)));
  }
  if (live.size() > kShown) absl::StrAppend(&out, ", +", live.size() - kShown);
  absl::StrAppend(&out, "]");
  return out;
}

void ProgressDisplay::ClearLive() {
  if (live_line_shown_) out_ << '\r' << kClearToEol;
}

void ProgressDisplay::Note(const std::string& line) {
  ClearLive();
  out_ << line << '\n';
  if (live_line_shown_) out_ << last_line_ << kClearToEol;
  out_ << std::flush;
}

void ProgressDisplay::Finish() {
  if (!live_line_shown_) return;
  // Show the final state of the line, which throttling may have skipped.
  out_ << '\r' << last_line_ << kClearToEol << '\n' << std::flush;
  live_line_shown_ = false;
}

}  // namespace prclient
