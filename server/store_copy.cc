#include "server/store_copy.h"

#include <utility>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "common/policy_codec.h"
#include "google/protobuf/util/message_differencer.h"
#include "server/names.h"

namespace policy_reuse::server {

namespace {

using ::google::protobuf::util::MessageDifferencer;

constexpr int kPageSize = 100;
constexpr int kEventRowsPerRead = 64;
constexpr size_t kProblemsNamed = 20;

// Equal as messages: serialized bytes may differ (map entries have no
// fixed order), the fields may not.
bool Same(const google::protobuf::Message& a, const google::protobuf::Message& b) {
  return MessageDifferencer::Equals(a, b);
}

absl::StatusOr<std::vector<pb::Domain>> AllDomains(Store& store) {
  std::vector<pb::Domain> all;
  std::string after;
  do {
    auto page = store.ListDomains(kPageSize, after);
    if (!page.ok()) return page.status();
    for (pb::Domain& d : page->items) all.push_back(std::move(d));
    after = page->next_key;
  } while (!after.empty());
  return all;
}

// Every job id, in order (damaged rows included: their stand-ins are listed).
absl::StatusOr<std::vector<int64_t>> AllJobIds(Store& store) {
  std::vector<int64_t> ids;
  std::string after;
  do {
    auto page = store.ListJobs(pb::JOB_STATE_UNSPECIFIED, kPageSize, after);
    if (!page.ok()) return page.status();
    for (const pb::Job& job : page->items) {
      auto id = ParseJobName("name", job.name());
      if (!id.ok()) return id.status();
      ids.push_back(*id);
    }
    after = page->next_key;
  } while (!after.empty());
  return ids;
}

struct PolicyData {
  pb::Policy meta;
  std::string table;
};

// A policy and its bytes; DATA_LOSS when the bytes fail the stored checksum
// or the metadata's.
absl::StatusOr<PolicyData> ReadPolicy(Store& store, const std::string& id) {
  PolicyData data;
  auto meta = store.GetPolicy(id);
  if (!meta.ok()) return meta.status();
  data.meta = *std::move(meta);
  auto table = store.GetPolicyTable(id);
  if (!table.ok()) return table.status();
  data.table = *std::move(table);
  if (const uint32_t actual = QTableChecksum(data.table); actual != data.meta.checksum()) {
    return absl::DataLossError(absl::StrCat("the Q table of policies/", id, " has checksum ",
                                            actual, " but its metadata says ",
                                            data.meta.checksum()));
  }
  return data;
}

bool SamePolicy(const PolicyData& a, const PolicyData& b) {
  return a.table == b.table && Same(a.meta, b.meta);
}

struct JobData {
  Store::JobRecord record;
  std::vector<EventBatch> events;
};

// A job's record and all its event rows; DATA_LOSS for a row that does not
// parse.
absl::StatusOr<JobData> ReadJob(Store& store, int64_t id) {
  JobData data;
  auto record = store.GetJobRecord(id);
  if (!record.ok()) return record.status();
  data.record = *std::move(record);
  int64_t after = 0;
  for (;;) {
    auto rows = store.ReadEventBatches(id, after, kEventRowsPerRead);
    if (!rows.ok()) return rows.status();
    if (rows->empty()) return data;
    for (EventBatch& row : *rows) data.events.push_back(std::move(row));
    after = data.events.back().last_sequence();
  }
}

// What differs between two reads of a job, for messages; empty when
// nothing does.
std::string JobDifference(const JobData& a, const JobData& b) {
  if (!Same(a.record.job, b.record.job)) return "its spec, state or result";
  if (a.record.domain_id != b.record.domain_id) return "its domain";
  if (a.record.request_id != b.record.request_id ||
      a.record.request_fingerprint != b.record.request_fingerprint) {
    return "its request_id";
  }
  if (a.record.damaged_data != b.record.damaged_data) return "its damaged bytes";
  if (a.events.size() != b.events.size()) {
    return absl::StrCat("its events (", b.events.size(), " rows against ", a.events.size(), ")");
  }
  for (size_t i = 0; i < a.events.size(); ++i) {
    if (a.events[i].first_sequence() != b.events[i].first_sequence() ||
        a.events[i].last_sequence() != b.events[i].last_sequence() ||
        a.events[i].Encode() != b.events[i].Encode()) {
      return absl::StrCat("its events from ", a.events[i].first_sequence(), " on");
    }
  }
  return "";
}

// The two passes over one pair of stores (see the header).
class Copier {
 public:
  Copier(Store& from, Store& to, const CopyOptions& options)
      : from_(from), to_(to), options_(options) {}

  absl::StatusOr<CopyReport> Run() {
    if (!options_.merge) {
      if (auto s = RefuseNonEmptyDestination(); !s.ok()) return s;
    }
    if (auto s = PlanDomains(); !s.ok()) return s;
    if (auto s = PlanPolicies(); !s.ok()) return s;
    if (auto s = PlanJobs(); !s.ok()) return s;
    if (!problems_.empty()) return Problems();
    for (const pb::Domain& domain : domains_) {
      if (auto s = CopyDomain(domain); !s.ok()) return Midway(domain.name(), s);
    }
    for (const std::string& id : policies_) {
      if (auto s = CopyPolicy(id); !s.ok()) return Midway("policies/" + id, s);
    }
    for (const int64_t id : jobs_) {
      if (auto s = CopyJob(id); !s.ok()) return Midway(JobName(id), s);
    }
    return report_;
  }

 private:
  absl::Status RefuseNonEmptyDestination() {
    std::vector<std::string> held;
    auto domains = AllDomains(to_);
    if (!domains.ok()) return domains.status();
    for (const pb::Domain& d : *domains) {
      if (!d.builtin()) held.push_back(d.name());
    }
    auto policies = to_.ListPolicies({}, 3, "");
    if (!policies.ok()) return policies.status();
    for (const pb::Policy& p : policies->items) held.push_back(p.name());
    auto jobs = to_.ListJobs(pb::JOB_STATE_UNSPECIFIED, 3, "");
    if (!jobs.ok()) return jobs.status();
    for (const pb::Job& j : jobs->items) held.push_back(j.name());
    if (held.empty()) return absl::OkStatus();
    if (held.size() > 6) held.resize(6);
    return absl::FailedPreconditionError(absl::StrCat(
        "the destination is not empty (it holds ", absl::StrJoin(held, ", "),
        ", ...): copy into a new database, or pass --merge to add to this one (items it "
        "already holds identically are skipped; an item that differs fails the copy)"));
  }

  // A source item that cannot be copied: a problem, or left behind when
  // `skip` says so.
  void CannotCopy(absl::Status why, bool skip) {
    if (skip) {
      report_.left_behind.push_back(std::string(why.message()));
    } else {
      problems_.push_back(std::move(why));
    }
  }
  void Differs(const std::string& name, absl::string_view how) {
    problems_.push_back(
        absl::FailedPreconditionError(absl::StrCat(name, " is in the destination already, ", how)));
  }

  absl::Status PlanDomains() {
    auto domains = AllDomains(from_);
    if (!domains.ok())
      return absl::Status(domains.status().code(), absl::StrCat("reading the source's domains: ",
                                                                domains.status().message()));
    for (pb::Domain& domain : *domains) {
      // Every store has its own built-in domains.
      if (domain.builtin()) {
        source_domains_.push_back(IdOfName(domain.name()));
        continue;
      }
      auto there = to_.GetDomain(IdOfName(domain.name()));
      if (there.ok()) {
        if (Same(*there, domain)) {
          ++report_.domains.identical;
        } else {
          Differs(domain.name(), "with another map or metadata");
        }
      } else if (absl::IsNotFound(there.status())) {
        domains_.push_back(domain);
      } else {
        return there.status();
      }
      source_domains_.push_back(IdOfName(domain.name()));
    }
    return absl::OkStatus();
  }

  absl::Status PlanPolicies() {
    for (const std::string& domain : source_domains_) {
      auto ids = from_.PolicyIdsOfDomain(domain);
      if (!ids.ok()) return ids.status();
      for (const std::string& id : *ids) {
        auto source = ReadPolicy(from_, id);
        if (absl::IsDataLoss(source.status())) {
          CannotCopy(source.status(), options_.skip_damaged);
          continue;
        }
        if (!source.ok()) return source.status();
        auto there = ReadPolicy(to_, id);
        if (there.ok()) {
          if (SamePolicy(*source, *there)) {
            ++report_.policies.identical;
          } else {
            Differs("policies/" + id,
                    absl::StrCat("with checksum ", there->meta.checksum(), " (the source's is ",
                                 source->meta.checksum(), ") or other metadata"));
          }
        } else if (absl::IsNotFound(there.status())) {
          policies_.push_back(id);
        } else if (absl::IsDataLoss(there.status())) {
          Differs("policies/" + id, absl::StrCat("damaged: ", there.status().message()));
        } else {
          return there.status();
        }
      }
    }
    return absl::OkStatus();
  }

  absl::Status PlanJobs() {
    auto ids = AllJobIds(from_);
    if (!ids.ok()) return ids.status();
    for (const int64_t id : *ids) {
      auto source = ReadJob(from_, id);
      if (absl::IsDataLoss(source.status())) {
        CannotCopy(source.status(), options_.skip_damaged);
        continue;
      }
      if (!source.ok()) return source.status();
      const pb::Job& job = source->record.job;
      if (!IsTerminal(job.state())) {
        CannotCopy(absl::FailedPreconditionError(absl::StrCat(
                       job.name(), " is ", pb::JobState_Name(job.state()),
                       ": let it end on the source (start prserver on it) or cancel it, or pass "
                       "--skip_active_jobs to leave it behind")),
                   options_.skip_active_jobs);
        continue;
      }
      auto there = ReadJob(to_, id);
      if (there.ok()) {
        if (const std::string how = JobDifference(*source, *there); how.empty()) {
          ++report_.jobs.identical;
        } else {
          Differs(job.name(), absl::StrCat("with other ", how));
        }
      } else if (absl::IsNotFound(there.status())) {
        jobs_.push_back(id);
      } else if (absl::IsDataLoss(there.status())) {
        Differs(job.name(), absl::StrCat("damaged: ", there.status().message()));
      } else {
        return there.status();
      }
    }
    return absl::OkStatus();
  }

  absl::Status Problems() const {
    std::vector<std::string> lines;
    for (size_t i = 0; i < problems_.size() && i < kProblemsNamed; ++i) {
      lines.push_back(std::string(problems_[i].message()));
    }
    if (problems_.size() > kProblemsNamed) {
      lines.push_back(absl::StrCat("and ", problems_.size() - kProblemsNamed, " more"));
    }
    // DATA_LOSS when the source is damaged, whatever else is wrong too.
    absl::StatusCode code = absl::StatusCode::kFailedPrecondition;
    for (const absl::Status& p : problems_) {
      if (absl::IsDataLoss(p)) code = absl::StatusCode::kDataLoss;
    }
    if (code == absl::StatusCode::kDataLoss) {
      lines.push_back("(--skip_damaged copies the rest and lists what it leaves behind)");
    }
    return absl::Status(code,
                        absl::StrCat("nothing was copied: ", problems_.size(),
                                     problems_.size() == 1 ? " problem:\n  " : " problems:\n  ",
                                     absl::StrJoin(lines, "\n  ")));
  }

  absl::Status Midway(const std::string& name, const absl::Status& s) const {
    return absl::Status(
        s.code(), absl::StrCat("copying ", name, ": ", s.message(),
                               "\nthe destination keeps what was copied before it; run the same "
                               "copy with --merge to go on"));
  }

  absl::Status CopyDomain(const pb::Domain& domain) {
    if (auto s = to_.CreateDomain(domain); !s.ok()) return s;
    auto back = to_.GetDomain(IdOfName(domain.name()));
    if (!back.ok()) return back.status();
    if (!Same(*back, domain)) return absl::DataLossError("it reads back different");
    ++report_.domains.copied;
    return absl::OkStatus();
  }

  absl::Status CopyPolicy(const std::string& id) {
    auto source = ReadPolicy(from_, id);
    if (!source.ok()) return source.status();
    if (auto s = to_.CopyInPolicy(source->meta, source->table); !s.ok()) return s;
    // The destination's checksum is its own, computed from the bytes it
    // stored: reading back checks it against them, and against the source's.
    auto back = ReadPolicy(to_, id);
    if (!back.ok()) return back.status();
    if (!SamePolicy(*source, *back)) {
      return absl::DataLossError(absl::StrCat("it reads back with checksum ", back->meta.checksum(),
                                              " (the source's is ", source->meta.checksum(),
                                              ") or other metadata"));
    }
    ++report_.policies.copied;
    return absl::OkStatus();
  }

  absl::Status CopyJob(int64_t id) {
    auto source = ReadJob(from_, id);
    if (!source.ok()) return source.status();
    if (auto s = to_.CopyInJob(source->record, source->events); !s.ok()) return s;
    auto back = ReadJob(to_, id);
    if (!back.ok()) return back.status();
    if (const std::string how = JobDifference(*source, *back); !how.empty()) {
      return absl::DataLossError(absl::StrCat("it reads back with other ", how));
    }
    ++report_.jobs.copied;
    report_.event_rows += static_cast<int64_t>(source->events.size());
    return absl::OkStatus();
  }

  Store& from_;
  Store& to_;
  const CopyOptions options_;
  CopyReport report_;
  std::vector<absl::Status> problems_;
  std::vector<std::string> source_domains_;  // Ids, built-in ones too.
  // What the second pass copies.
  std::vector<pb::Domain> domains_;
  std::vector<std::string> policies_;
  std::vector<int64_t> jobs_;
};

}  // namespace

absl::StatusOr<CopyReport> CopyStore(Store& from, Store& to, const CopyOptions& options) {
  return Copier(from, to, options).Run();
}

}  // namespace policy_reuse::server
