// Request validation fed protobuf bytes: the bytes are parsed as a
// SubmitTaskRequest and as a bare JobSpec, and NormalizeJobSpec checks them
// against a real Store (fuzz_store.h). Beyond not crashing:
//  - errors are client errors with a message, never INTERNAL or UNKNOWN;
//  - normalizing is idempotent: a normalized spec normalizes to itself;
//  - what validation accepts, the job runner can run: the domain, the task,
//    every candidate's table and the learning parameters all pass the
//    checks that RunJob and RunPolicyReuse make, so an accepted job never
//    fails on its input after it was queued.
#include <cstddef>
#include <cstdint>
#include <memory>
#include <vector>

#include "common/environment.h"
#include "common/exploration.h"
#include "common/policy_codec.h"
#include "common/policy_reuse.h"
#include "google/protobuf/util/message_differencer.h"
#include "server/names.h"
#include "server/validation.h"
#include "tests/fuzz/fuzz_check.h"
#include "tests/fuzz/fuzz_store.h"

namespace {

using namespace policy_reuse;
using namespace policy_reuse::server;

void CheckClientError(const absl::Status& s) {
  FUZZ_CHECK(!s.ok());
  FUZZ_CHECK(!s.message().empty());
  FUZZ_CHECK(s.code() == absl::StatusCode::kInvalidArgument ||
             s.code() == absl::StatusCode::kNotFound ||
             s.code() == absl::StatusCode::kAlreadyExists);
}

// The checks RunJob (server/job_runner.cc) and RunPolicyReuse make on a
// queued spec, in the same order.
void CheckRunnable(const pb::JobSpec& spec, Store& store) {
  FUZZ_CHECK(spec.has_total_trials() && spec.has_selection_trials() && spec.has_reuse_trials());
  FUZZ_CHECK(spec.total_trials().value() ==
             spec.selection_trials().value() + spec.reuse_trials().value());
  FUZZ_CHECK(spec.total_trials().value() >= 1 && spec.total_trials().value() <= kMaxJobTrials);
  FUZZ_CHECK(spec.has_seed());
  FUZZ_CHECK(spec.from_scratch() == (spec.candidate_policies_size() == 0));

  auto domain_id = ParseDomainName("spec.domain", spec.domain());
  FUZZ_CHECK(domain_id.ok());
  auto domain = store.GetDomain(*domain_id);
  FUZZ_CHECK(domain.ok());
  auto map = GridMap::Parse(domain->map_text());
  FUZZ_CHECK(map.ok());
  auto task = TaskFromProto("spec.task", spec.task(), *map);
  FUZZ_CHECK(task.ok());
  auto env = Environment::Create(*map, *task);
  FUZZ_CHECK(env.ok());

  std::vector<QTable> tables;
  for (const std::string& name : spec.candidate_policies()) {
    auto id = ParsePolicyName("candidate", name);
    FUZZ_CHECK(id.ok());
    auto bytes = store.GetPolicyTable(*id);
    FUZZ_CHECK(bytes.ok());
    auto q = DecodeQTableBinary(*bytes);
    FUZZ_CHECK(q.ok());
    FUZZ_CHECK(q->num_states() == env->num_states());
    tables.push_back(*std::move(q));
  }

  const PolicyReuseConfig config = PolicyReuseConfigOf(spec);
  FUZZ_CHECK(ValidatePolicyReuse(config, static_cast<int>(tables.size()), env->num_states()).ok());
  if (tables.empty()) {
    FUZZ_CHECK(MakeExplorer(config.scratch_strategy).ok());
  } else {
    StrategySpec pi_reuse = PaperStrategy(StrategyKind::kPiReuse);
    pi_reuse.psi = config.psi;
    pi_reuse.upsilon = config.upsilon;
    FUZZ_CHECK(MakeExplorer(pi_reuse, &tables[0], env->num_states()).ok());
  }
}

void CheckSpec(const pb::JobSpec& in) {
  Store& store = fuzzing::FuzzStore();
  auto spec = NormalizeJobSpec(in, store);
  if (!spec.ok()) {
    CheckClientError(spec.status());
    return;
  }
  auto again = NormalizeJobSpec(*spec, store);
  FUZZ_CHECK(again.ok());
  FUZZ_CHECK(google::protobuf::util::MessageDifferencer::Equals(*spec, *again));
  CheckRunnable(*spec, store);
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  fuzzing::FuzzStore();  // Opened before the first input, not timed with it.
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  pb::SubmitTaskRequest request;
  if (request.ParseFromArray(data, static_cast<int>(size)) && request.has_spec()) {
    CheckSpec(request.spec());
  }
  pb::JobSpec spec;
  if (spec.ParseFromArray(data, static_cast<int>(size))) CheckSpec(spec);
  return 0;
}
