// Writes the seed corpus of every fuzz target under the directory given as
// the only argument (tests/fuzz/corpus in the repository):
//   ninja -C build-fuzz pr_fuzz_seeds && build-fuzz/tests/fuzz/pr_fuzz_seeds tests/fuzz/corpus
// The outputs are committed; rerun this after a format change.
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include "common/office.h"
#include "common/policy_codec.h"
#include "common/q_table.h"
#include "policyreuse/v1/policy_reuse.pb.h"
#include "server/names.h"

namespace {

using namespace policy_reuse;
namespace pb = ::policyreuse::v1;
namespace fs = std::filesystem;

fs::path root;

void Write(const std::string& target, const std::string& name, const std::string& bytes) {
  const fs::path dir = root / target;
  fs::create_directories(dir);
  std::ofstream(dir / name, std::ios::binary) << bytes;
}

QTable Table(int num_states) {
  QTable q(num_states);
  for (size_t i = 0; i < q.values().size(); ++i) q.mutable_values()[i] = 0.25 * (i % 7) - 0.5;
  if (!q.values().empty()) q.mutable_values()[0] = -0.0;  // Signed zero survives round trips.
  return q;
}

pb::JobSpec OfficeSpec(int x, int y) {
  pb::JobSpec spec;
  spec.set_domain("domains/office");
  pb::Cell* goal = spec.mutable_task()->add_goals();
  goal->set_x(x);
  goal->set_y(y);
  spec.mutable_seed()->set_value(7);
  return spec;
}

void WriteRequest(const std::string& name, const pb::JobSpec& spec,
                  const std::string& request_id = "") {
  pb::SubmitTaskRequest request;
  *request.mutable_spec() = spec;
  request.set_request_id(request_id);
  Write("job_spec", name, request.SerializeAsString());
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: %s CORPUS_DIR\n", argv[0]);
    return 1;
  }
  root = argv[1];

  const std::string office(OfficeMapText());
  Write("grid_map", "office.map", office);
  Write("grid_map", "tiny.map", "#####\n#...#\n#.#.#\n#####\n");
  Write("grid_map", "crlf.map", "###\r\n#.#\r\n###\r\n");
  Write("grid_map", "ragged.map", "####\n#..#\n###\n");

  for (int states : {1, 3, 20}) {
    const QTable q = Table(states);
    Write("qtable_binary", "states-" + std::to_string(states) + ".prqt", EncodeQTableBinary(q));
    Write("qtable_json", "states-" + std::to_string(states) + ".json", EncodeQTableJson(q));
  }
  Write("qtable_json", "minimal.json",
        R"({"format":"policy-reuse/q-table","version":1,"q":[[1,2.5,-3e-7,0]]})");

  for (const char* key : {"omega1", "42", "p-00000000002a", "tiny-a"}) {
    Write("page_token", std::string(key) + ".token",
          server::EncodePageToken("jobs", "state=1", key));
  }
  Write("page_token", "not-base64.token", "v1:omega1");

  for (const char* name : {"domains/office", "policies/omega1", "policies/job-3", "jobs/1",
                           "jobs/1234567", "omega4"}) {
    std::string file(name);
    for (char& c : file) c = c == '/' ? '_' : c;
    Write("names", file + ".name", name);
  }

  // Policy Reuse of the whole library, as `prclient submit-task` sends it.
  WriteRequest("reuse-library.pb", OfficeSpec(12, 15), "req-1");
  // Named candidates and every parameter, the slow reuse job of the tests
  // (gamma 0, H 1000).
  pb::JobSpec reuse = OfficeSpec(12, 15);
  reuse.add_candidate_policies("policies/omega1");
  reuse.add_candidate_policies("policies/omega2");
  reuse.mutable_total_trials()->set_value(2000);
  reuse.mutable_selection_trials()->set_value(100);
  reuse.mutable_gamma()->set_value(0);
  reuse.mutable_horizon()->set_value(1000);
  reuse.mutable_alpha()->set_value(0.05);
  reuse.mutable_psi()->set_value(1);
  reuse.mutable_upsilon()->set_value(0.95);
  reuse.set_policy_id("learned");
  reuse.set_policy_display_name("Omega by reuse");
  (*reuse.mutable_policy_labels())["team"] = "nav";
  WriteRequest("reuse-named.pb", reuse);
  // From scratch, several goals.
  pb::JobSpec scratch = OfficeSpec(20, 4);
  pb::Cell* second = scratch.mutable_task()->add_goals();
  second->set_x(3);
  second->set_y(3);
  scratch.set_from_scratch(true);
  scratch.mutable_total_trials()->set_value(500);
  scratch.set_skip_library(true);
  WriteRequest("scratch.pb", scratch);
  // The second domain of the fuzz store.
  pb::JobSpec tiny;
  tiny.set_domain("domains/tiny");
  pb::Cell* g = tiny.mutable_task()->add_goals();
  g->set_x(3);
  g->set_y(2);
  tiny.add_candidate_policies("policies/tiny-a");
  WriteRequest("tiny.pb", tiny);
  Write("job_spec", "bare-spec.pb", OfficeSpec(1, 1).SerializeAsString());
  return 0;
}
