#include "common/library_prior.h"

#include <algorithm>
#include <cmath>
#include <deque>
#include <limits>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "common/bandit.h"

namespace policy_reuse {

int PriorCandidateCount(const MethodConfig& config, const PriorConfig& prior) {
  if (prior.max_candidates > 0) return prior.max_candidates;
  int m = std::max(1, config.selection_trials / std::max(1, prior.min_trials_per_candidate));
  if (config.kind == MethodKind::kBandit) {
    while (m > 1 && BanditMinSelectionTrials(m) > config.selection_trials) --m;
  }
  return m;
}

std::vector<int> GoalDistances(const GridMap& map, const Task& task) {
  std::vector<int> dist(map.num_cells(), -1);
  std::vector<int> queue;
  queue.reserve(map.num_cells());
  for (const Cell& g : task.goals) {
    if (map.IsWall(g) || dist[map.Index(g)] == 0) continue;
    dist[map.Index(g)] = 0;
    queue.push_back(map.Index(g));
  }
  static constexpr int kDx[] = {0, 1, 0, -1};
  static constexpr int kDy[] = {-1, 0, 1, 0};
  for (size_t head = 0; head < queue.size(); ++head) {
    const Cell c = map.CellAt(queue[head]);
    for (int a = 0; a < 4; ++a) {
      const Cell n{c.x + kDx[a], c.y + kDy[a]};
      if (map.IsWall(n)) continue;
      const int i = map.Index(n);
      if (dist[i] >= 0) continue;
      dist[i] = dist[queue[head]] + 1;
      queue.push_back(i);
    }
  }
  return dist;
}

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

std::string DistanceText(double d) {
  return std::isinf(d) ? "unknown or unreachable" : absl::StrFormat("%.1f cells", d);
}

}  // namespace

absl::StatusOr<PriorRanking> RankLibrary(const GridMap& map, const Task& task,
                                         const std::vector<LibraryEntry>& library,
                                         const PriorConfig& config, int m) {
  if (auto s = ValidateTask(map, task); !s.ok()) return s;
  if (m < 1) return absl::InvalidArgumentError(absl::StrCat("m is ", m, "; it must be >= 1"));
  PriorRanking ranking;
  ranking.library_size = static_cast<int>(library.size());
  std::vector<int> same;
  for (int e = 0; e < ranking.library_size; ++e) {
    if (library[e].num_states == map.num_cells()) {
      same.push_back(e);
    } else {
      ++ranking.other_domain;
    }
  }
  if (static_cast<int>(same.size()) <= m) {
    for (const int e : same) {
      RankedEntry r;
      r.entry = e;
      r.stored_similarity = library[e].stored_similarity;
      r.reason = absl::StrCat("the library's ", same.size(),
                              " policies of this domain fit the budget of ", m);
      ranking.considered.push_back(std::move(r));
    }
    ranking.summary =
        absl::StrCat("all ", same.size(), " policies of this domain considered (at most ", m,
                     " fit the budget)");
    return ranking;
  }

  ranking.ranked = true;
  const std::vector<int> dist =
      config.use_goal_distance ? GoalDistances(map, task) : std::vector<int>();
  struct Key {
    int labels = 0;
    bool has_similarity = false;
    double similarity = 0;
    double distance = kInf;
    int entry = 0;
  };
  std::vector<Key> keys;
  keys.reserve(same.size());
  for (const int e : same) {
    const LibraryEntry& entry = library[e];
    Key k;
    k.entry = e;
    for (const std::string& label : config.labels) {
      if (std::find(entry.labels.begin(), entry.labels.end(), label) != entry.labels.end()) {
        ++k.labels;
      }
    }
    if (config.use_stored_similarity && entry.stored_similarity.has_value()) {
      k.has_similarity = true;
      k.similarity = *entry.stored_similarity;
    }
    if (config.use_goal_distance && !entry.goals.empty()) {
      double sum = 0;
      for (const Cell& g : entry.goals) {
        const int d = map.InBounds(g) ? dist[map.Index(g)] : -1;
        if (d < 0) {
          sum = kInf;
          break;
        }
        sum += d;
      }
      k.distance = sum / static_cast<double>(entry.goals.size());
    }
    keys.push_back(k);
  }
  auto better = [](const Key& a, const Key& b) {
    if (a.labels != b.labels) return a.labels > b.labels;
    if (a.has_similarity != b.has_similarity) return a.has_similarity;
    if (a.has_similarity && a.similarity != b.similarity) return a.similarity > b.similarity;
    if (a.distance != b.distance) return a.distance < b.distance;
    return a.entry < b.entry;
  };
  std::partial_sort(keys.begin(), keys.begin() + m, keys.end(), better);
  for (int i = 0; i < m; ++i) {
    const Key& k = keys[i];
    RankedEntry r;
    r.entry = k.entry;
    r.goal_distance = k.distance;
    r.labels_matched = k.labels;
    if (k.has_similarity) r.stored_similarity = k.similarity;
    std::vector<std::string> why;
    if (!config.labels.empty()) {
      // Which, for the job's explanation (only the top m pay for this).
      std::vector<std::string> matched;
      const std::vector<std::string>& has = library[k.entry].labels;
      for (const std::string& label : config.labels) {
        if (std::find(has.begin(), has.end(), label) != has.end()) matched.push_back(label);
      }
      why.push_back(absl::StrCat(k.labels, " of the ", config.labels.size(), " labels named",
                                 matched.empty() ? "" : " (" + absl::StrJoin(matched, ", ") + ")"));
    }
    if (k.has_similarity) why.push_back(absl::StrFormat("stored similarity %.3f", k.similarity));
    if (config.use_goal_distance) {
      why.push_back(absl::StrCat("goals at ", DistanceText(k.distance), " from the task's"));
    }
    r.reason = absl::StrCat("rank ", i + 1, " of ", same.size(), ": ", absl::StrJoin(why, ", "));
    ranking.considered.push_back(std::move(r));
  }
  ranking.not_considered = static_cast<int>(same.size()) - m;
  std::vector<std::string> by;
  if (!config.labels.empty()) by.push_back("labels named");
  if (config.use_stored_similarity) by.push_back("stored similarity");
  if (config.use_goal_distance) by.push_back("goal distance");
  ranking.summary = absl::StrCat("top ", m, " of ", same.size(), " policies of this domain by ",
                                 by.empty() ? "library order" : absl::StrJoin(by, ", then "));
  if (ranking.other_domain > 0) {
    absl::StrAppend(&ranking.summary, "; ", ranking.other_domain, " of other domains left out");
  }
  return ranking;
}

absl::StatusOr<LibraryRunResult> RunOnLibrary(Environment& env, const Task& task,
                                              const std::vector<LibraryEntry>& library,
                                              const PolicyLoader& load, const MethodConfig& config,
                                              const PriorConfig& prior, Rng& rng,
                                              MethodObserver* observer) {
  auto method = MakeMethod(config);
  if (!method.ok()) return method.status();
  auto ranking = RankLibrary(env.map(), task, library, prior, PriorCandidateCount(config, prior));
  if (!ranking.ok()) return ranking.status();
  std::vector<const QTable*> candidates;
  for (const RankedEntry& r : ranking->considered) {
    auto q = load(r.entry);
    if (!q.ok()) return q.status();
    candidates.push_back(*q);
  }
  auto run = (*method)->Run(env, candidates, rng, observer);
  if (!run.ok()) return run.status();
  return LibraryRunResult{*std::move(ranking), *std::move(run)};
}

}  // namespace policy_reuse
