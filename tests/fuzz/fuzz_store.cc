#include "tests/fuzz/fuzz_store.h"

#include <stdlib.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>

#include "common/grid_map.h"
#include "common/office.h"
#include "common/policy_codec.h"
#include "common/q_table.h"

namespace policy_reuse::fuzzing {
namespace {

namespace pb = ::policyreuse::v1;

// 5x4 with six free cells: small enough that goal lists covering it fit in
// a short input.
constexpr char kTinyMap[] =
    "#####\n"
    "#...#\n"
    "#...#\n"
    "#####\n";

void Check(const absl::Status& s, const char* what) {
  if (s.ok()) return;
  std::fprintf(stderr, "fuzz store: %s: %s\n", what, s.ToString().c_str());
  std::abort();
}

void AddPolicy(server::Store& store, const std::string& id, const std::string& domain,
               int num_states, int goal_x, int goal_y) {
  // Distinct, finite values, so that the tables are not all ties.
  QTable q(num_states);
  for (size_t i = 0; i < q.values().size(); ++i) q.mutable_values()[i] = 0.001 * (i % 97);
  const std::string bytes = EncodeQTableBinary(q);
  pb::Policy p;
  p.set_name("policies/" + id);
  p.set_domain(domain);
  pb::Cell* goal = p.mutable_task()->add_goals();
  goal->set_x(goal_x);
  goal->set_y(goal_y);
  p.set_num_states(num_states);
  Check(store.InsertPolicy(p, bytes), "inserting a policy");
}

// The store's directory, removed at exit (libFuzzer ends a timed run with
// exit()), so that runs do not pile up in the temporary directory.
std::string* directory = nullptr;

void RemoveDirectory() {
  std::error_code ec;
  std::filesystem::remove_all(*directory, ec);
}

server::Store* Open() {
  std::string tmpl = (std::filesystem::temp_directory_path() / "prfuzz-XXXXXX").string();
  if (mkdtemp(tmpl.data()) == nullptr) {
    std::perror("fuzz store: mkdtemp");
    std::abort();
  }
  directory = new std::string(tmpl);
  std::atexit(RemoveDirectory);
  auto store = server::Store::Open(tmpl + "/library.db");
  Check(store.status(), "opening the store");

  const GridMap tiny = *GridMap::Parse(kTinyMap);
  pb::Domain domain;
  domain.set_name("domains/tiny");
  domain.set_map_text(kTinyMap);
  domain.set_width(tiny.width());
  domain.set_height(tiny.height());
  domain.set_num_states(tiny.num_cells());
  Check((*store)->CreateDomain(domain), "creating domains/tiny");

  const int office_states = OfficeMap().num_cells();
  for (int i = 1; i <= 2; ++i) {
    const Task t = OfficePastTask(i);
    AddPolicy(**store, "omega" + std::to_string(i), "domains/office", office_states, t.goals[0].x,
              t.goals[0].y);
  }
  AddPolicy(**store, "tiny-a", "domains/tiny", tiny.num_cells(), 1, 1);
  return store->release();
}

}  // namespace

server::Store& FuzzStore() {
  static server::Store* store = Open();
  return *store;
}

}  // namespace policy_reuse::fuzzing
