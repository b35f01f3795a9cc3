#include "server/similarity_prior.h"

#include <algorithm>
#include <limits>
#include <set>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "server/names.h"
#include "server/quote.h"

namespace policy_reuse::server {
namespace {

constexpr char kField[] = "spec.prior_similarity_job";

absl::Status Invalid(absl::string_view problem) {
  return absl::InvalidArgumentError(absl::StrCat(kField, " ", problem));
}

std::set<std::pair<int, int>> GoalSet(const pb::Task& task) {
  std::set<std::pair<int, int>> goals;
  for (const pb::Cell& c : task.goals()) goals.insert({c.x(), c.y()});
  return goals;
}

}  // namespace

absl::StatusOr<StoredColumn> StoredSimilarityColumn(const pb::JobSpec& spec, const Task& task,
                                                    const GridMap& map, Store& store) {
  auto id = ParseJobName(kField, spec.prior_similarity_job());
  if (!id.ok()) return id.status();
  auto job = store.GetJob(*id);
  if (absl::IsNotFound(job.status())) {
    return Invalid(
        absl::StrCat("is ", Quote(spec.prior_similarity_job()), ", which does not exist"));
  }
  if (!job.ok()) return job.status();
  if (!job->spec().has_similarity()) {
    return Invalid(absl::StrCat("is ", job->name(), ", which is not a similarity job"));
  }
  if (job->state() != pb::JOB_STATE_SUCCEEDED) {
    return Invalid(absl::StrCat("is ", job->name(), ", which is ", pb::JobState_Name(job->state()),
                                "; it must have SUCCEEDED"));
  }
  if (job->spec().domain() != spec.domain()) {
    return Invalid(absl::StrCat("is ", job->name(), ", a matrix of ", job->spec().domain(),
                                ", not of ", spec.domain()));
  }
  const pb::SimilarityMatrix& m = job->result().similarity_matrix();
  const int n = m.policies_size();
  if (n == 0 || m.tasks_size() != n || m.mean_size() != n * n) {
    return absl::DataLossError(absl::StrCat(job->name(), ": its stored matrix is damaged"));
  }

  pb::Task this_task;
  for (const Cell& c : task.goals) {
    pb::Cell* out = this_task.add_goals();
    out->set_x(c.x);
    out->set_y(c.y);
  }
  const auto goals = GoalSet(this_task);
  int column = -1;
  for (int j = 0; j < n && column < 0; ++j) {
    if (GoalSet(m.tasks(j)) == goals) column = j;
  }
  StoredColumn out;
  out.measured = column >= 0;
  double distance = 0;
  if (column < 0) {
    const std::vector<int> dist = GoalDistances(map, task);
    double best = std::numeric_limits<double>::infinity();
    for (int j = 0; j < n; ++j) {
      double sum = 0;
      for (const pb::Cell& c : m.tasks(j).goals()) {
        const Cell cell{c.x(), c.y()};
        const int d = map.InBounds(cell) ? dist[map.Index(cell)] : -1;
        sum += d < 0 ? std::numeric_limits<double>::infinity() : d;
      }
      const double mean = m.tasks(j).goals().empty() ? std::numeric_limits<double>::infinity()
                                                     : sum / m.tasks(j).goals_size();
      if (mean < best) best = mean, column = j;
    }
    if (column < 0) column = 0;  // No task reachable: any column is as good a guess.
    distance = best;
  }
  for (int i = 0; i < n; ++i) out.w[m.policies(i)] = m.mean(i * n + column);
  out.description = out.measured
                        ? absl::StrCat("stored similarity from ", job->name(), ", column ",
                                       m.policies(column), " (this task: measured)")
                        : absl::StrFormat(
                              "stored similarity from %s, column %s (an estimate: its goals %.1f "
                              "cells from this task's)",
                              job->name(), m.policies(column), distance);
  return out;
}

absl::StatusOr<std::string> LatestSimilarityJob(Store& store, const std::string& domain_id) {
  auto ids = store.JobIdsInState(pb::JOB_STATE_SUCCEEDED);
  if (!ids.ok()) return ids.status();
  auto policy_ids = store.PolicyIdsOfDomain(domain_id);
  if (!policy_ids.ok()) return policy_ids.status();
  std::set<std::string> library;
  for (const std::string& id : *policy_ids) library.insert(PolicyName(id));
  const std::string domain = DomainName(domain_id);
  for (auto it = ids->rbegin(); it != ids->rend(); ++it) {
    auto job = store.GetJob(*it);
    if (absl::IsNotFound(job.status())) continue;  // Deleted meanwhile.
    if (!job.ok()) return job.status();
    if (!job->spec().has_similarity() || job->spec().domain() != domain ||
        job->state() != pb::JOB_STATE_SUCCEEDED) {
      continue;
    }
    const auto& policies = job->result().similarity_matrix().policies();
    if (std::any_of(policies.begin(), policies.end(),
                    [&](const std::string& p) { return library.count(p) > 0; })) {
      return job->name();
    }
  }
  return absl::FailedPreconditionError(
      absl::StrCat(kField, " is \"", kLatestSimilarityJob, "\" but ", domain,
                   " has no SUCCEEDED similarity job with a policy of its library"));
}

void ApplyStoredColumn(const StoredColumn& column, std::vector<LibraryEntry>& library) {
  for (LibraryEntry& e : library) {
    if (auto it = column.w.find(e.id); it != column.w.end()) e.stored_similarity = it->second;
  }
}

}  // namespace policy_reuse::server
