// The modules behind the RPC handlers in-process, on a real SQLite file:
// the library (domains, policies, paging, imports) and the jobs.
#include <memory>
#include <set>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "common/office.h"
#include "common/policy_codec.h"
#include "common/policy_reuse.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "server/job_stream.h"
#include "server/jobs.h"
#include "server/library.h"
#include "server/scheduler.h"
#include "server/store.h"
#include "tests/support/temp_dir.h"

namespace policy_reuse::server {
namespace {

using ::testing::HasSubstr;

class LibraryModuleTest : public ::testing::Test {
 protected:
  void SetUp() override {
    auto store = Store::Open(dir_.path() + "/library.db");
    ASSERT_TRUE(store.ok()) << store.status();
    store_ = *std::move(store);
  }

  Library MakeLibrary(LibraryOptions options = {}) { return Library(*store_, options); }

  static pb::CreateDomainRequest DomainRequest(const std::string& id, int width) {
    pb::CreateDomainRequest request;
    request.set_domain_id(id);
    // Walls all round, free cells inside.
    const std::string wall(width, '#');
    std::string text = wall + "\n";
    for (int y = 1; y < 9; ++y) absl::StrAppend(&text, "#", std::string(width - 2, '.'), "#\n");
    text += wall + "\n";
    request.mutable_domain()->set_map_text(text);
    return request;
  }

  // The first (and only) message of an import of a fresh office table.
  static pb::ImportPolicyRequest ImportRequest(const std::string& id, int x, int y) {
    pb::ImportPolicyRequest request;
    request.set_policy_id(id);
    request.mutable_policy()->set_domain("domains/office");
    pb::Cell* goal = request.mutable_policy()->mutable_task()->add_goals();
    goal->set_x(x);
    goal->set_y(y);
    request.set_format(pb::EXPORT_FORMAT_BINARY);
    request.set_data(EncodeQTableBinary(QTable(OfficeMap().num_cells(), 0.25)));
    return request;
  }

  absl::StatusOr<pb::Policy> Import(Library& library, pb::ImportPolicyRequest request) {
    auto import = library.BeginImport();
    if (!import.ok()) return import.status();
    if (auto s = (*import)->Add(request); !s.ok()) return s;
    return library.FinishImport(**import);
  }

  testing::TempDir dir_;
  std::unique_ptr<Store> store_;
};

TEST_F(LibraryModuleTest, ErrorsNameTheField) {
  Library library = MakeLibrary();
  auto bad_id = library.CreateDomain(DomainRequest("Not_An_Id", 5));
  EXPECT_EQ(bad_id.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(bad_id.status().message()), HasSubstr("domain_id"));
  pb::CreateDomainRequest one_cell = DomainRequest("tiny", 3);
  one_cell.mutable_domain()->set_map_text("###\n#.#\n###\n");
  auto tiny = library.CreateDomain(one_cell);
  EXPECT_THAT(std::string(tiny.status().message()), HasSubstr("domain.map_text"));
  pb::GetDomainRequest get;
  get.set_name("policies/x");
  EXPECT_THAT(std::string(library.GetDomain(get).status().message()), HasSubstr("name"));
}

TEST_F(LibraryModuleTest, PagesStayUnderTheMessageLimitAndListEveryDomainOnce) {
  // 64 KiB of message allow a page of 32 KiB: three of these 10 KB domains.
  Library library = MakeLibrary({.max_message_bytes = 64 << 10});
  std::set<std::string> created = {"domains/office"};
  for (int i = 0; i < 10; ++i) {
    auto domain = library.CreateDomain(DomainRequest(absl::StrCat("wide-", i), 1000));
    ASSERT_TRUE(domain.ok()) << domain.status();
    created.insert(domain->name());
  }
  std::set<std::string> listed;
  pb::ListDomainsRequest request;
  request.set_page_size(1000);
  int pages = 0;
  do {
    auto page = library.ListDomains(request);
    ASSERT_TRUE(page.ok()) << page.status();
    ++pages;
    EXPECT_GT(page->domains_size(), 0);
    EXPECT_LE(page->ByteSizeLong(), size_t{64} << 10);
    for (const pb::Domain& d : page->domains()) EXPECT_TRUE(listed.insert(d.name()).second);
    request.set_page_token(page->next_page_token());
  } while (!request.page_token().empty());
  EXPECT_EQ(listed, created);
  EXPECT_GE(pages, 3);
}

TEST_F(LibraryModuleTest, APageTokenIsBoundToItsFilter) {
  Library library = MakeLibrary();
  for (int i = 0; i < 3; ++i)
    ASSERT_TRUE(Import(library, ImportRequest(absl::StrCat("p", i), 1, 1)).ok());
  pb::ListPoliciesRequest request;
  request.set_page_size(1);
  request.set_domain("domains/office");
  auto first = library.ListPolicies(request);
  ASSERT_TRUE(first.ok()) << first.status();
  ASSERT_FALSE(first->next_page_token().empty());
  request.set_page_token(first->next_page_token());
  EXPECT_TRUE(library.ListPolicies(request).ok());
  (*request.mutable_labels())["team"] = "a";
  auto other = library.ListPolicies(request);
  EXPECT_EQ(other.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(other.status().message()), HasSubstr("page_token"));
}

TEST_F(LibraryModuleTest, ImportsAreLimitedAndMeasureTheSameGainForTheSameTable) {
  Library library = MakeLibrary({.max_concurrent_imports = 1});
  {
    auto open = library.BeginImport();
    ASSERT_TRUE(open.ok());
    auto second = library.BeginImport();
    EXPECT_EQ(second.status().code(), absl::StatusCode::kResourceExhausted);
    EXPECT_THAT(std::string(second.status().message()), HasSubstr("--max_concurrent_imports"));
  }
  auto a = Import(library, ImportRequest("same-a", 5, 5));
  auto b = Import(library, ImportRequest("same-b", 5, 5));
  ASSERT_TRUE(a.ok()) << a.status();
  ASSERT_TRUE(b.ok()) << b.status();
  EXPECT_EQ(a->measured_gain(), b->measured_gain());
  EXPECT_EQ(a->num_states(), OfficeMap().num_cells());
  // The response's checksum is the one the store keeps.
  pb::GetPolicyRequest get;
  get.set_name("policies/same-a");
  auto stored = library.GetPolicy(get);
  ASSERT_TRUE(stored.ok());
  EXPECT_EQ(stored->checksum(), a->checksum());
  get.set_view(pb::POLICY_VIEW_FULL);
  auto full = library.GetPolicy(get);
  ASSERT_TRUE(full.ok());
  EXPECT_EQ(full->greedy_actions().size(), static_cast<size_t>(OfficeMap().num_cells()));
  EXPECT_EQ(full->q_table().values_size(), OfficeMap().num_cells() * kNumActions);
}

TEST_F(LibraryModuleTest, ExportStopsWhenTheClientGoesAway) {
  Library library = MakeLibrary({.max_message_bytes = 4096});
  ASSERT_TRUE(Import(library, ImportRequest("big", 2, 2)).ok());
  pb::ExportPolicyRequest request;
  request.set_name("policies/big");
  std::string data;
  int messages = 0;
  ASSERT_TRUE(library
                  .ExportPolicy(request,
                                [&](const pb::ExportPolicyResponse& m) {
                                  EXPECT_LE(m.ByteSizeLong(), 4096u);
                                  EXPECT_EQ(m.has_policy(), messages == 0);
                                  ++messages;
                                  data += m.data();
                                  return true;
                                })
                  .ok());
  EXPECT_GT(messages, 1);
  auto q = DecodeQTableBinary(data);
  ASSERT_TRUE(q.ok()) << q.status();
  EXPECT_EQ(q->values()[0], 0.25);
  int written = 0;
  const absl::Status gone =
      library.ExportPolicy(request, [&](const pb::ExportPolicyResponse&) { return ++written < 2; });
  EXPECT_TRUE(absl::IsCancelled(gone)) << gone;
  EXPECT_EQ(written, 2);
}

class JobsModuleTest : public LibraryModuleTest {
 protected:
  void SetUp() override {
    LibraryModuleTest::SetUp();
    SchedulerOptions options;
    options.workers = 1;
    scheduler_ = std::make_unique<Scheduler>(*store_, streams_, options);
    ASSERT_TRUE(scheduler_->Start().ok());
  }
  void TearDown() override { scheduler_.reset(); }

  static pb::SubmitTaskRequest Request(const std::string& request_id) {
    pb::SubmitTaskRequest request;
    request.set_request_id(request_id);
    request.mutable_spec()->set_domain("domains/office");
    pb::Cell* goal = request.mutable_spec()->mutable_task()->add_goals();
    goal->set_x(3);
    goal->set_y(3);
    request.mutable_spec()->mutable_total_trials()->set_value(20);
    request.mutable_spec()->set_skip_library(true);
    return request;
  }

  StreamRegistry streams_;
  std::unique_ptr<Scheduler> scheduler_;
};

TEST_F(JobsModuleTest, ASpecGetsTheCoresDefaultsAndARetryGetsTheSameJob) {
  Jobs jobs(*store_, *scheduler_, {});
  auto job = jobs.SubmitTask(Request("retry-1"));
  ASSERT_TRUE(job.ok()) << job.status();
  const PolicyReuseConfig core;
  EXPECT_EQ(job->spec().alpha().value(), core.learning.alpha);
  EXPECT_EQ(job->spec().gamma().value(), core.learning.gamma);
  EXPECT_EQ(job->spec().horizon().value(), core.learning.horizon);
  EXPECT_EQ(job->spec().psi().value(), core.psi);
  EXPECT_EQ(job->spec().upsilon().value(), core.upsilon);
  auto again = jobs.SubmitTask(Request("retry-1"));
  ASSERT_TRUE(again.ok());
  EXPECT_EQ(again->name(), job->name());
  pb::SubmitTaskRequest changed = Request("retry-1");
  changed.mutable_spec()->mutable_total_trials()->set_value(21);
  EXPECT_EQ(jobs.SubmitTask(changed).status().code(), absl::StatusCode::kInvalidArgument);
  pb::GetJobRequest get;
  get.set_name(job->name());
  EXPECT_TRUE(jobs.GetJob(get).ok());
}

TEST_F(JobsModuleTest, ListsJobsByStateInPages) {
  Jobs jobs(*store_, *scheduler_, {});
  std::set<std::string> submitted;
  for (int i = 0; i < 5; ++i) {
    auto job = jobs.SubmitTask(Request(absl::StrCat("list-", i)));
    ASSERT_TRUE(job.ok()) << job.status();
    submitted.insert(job->name());
  }
  std::set<std::string> listed;
  pb::ListJobsRequest request;
  request.set_page_size(2);
  do {
    auto page = jobs.ListJobs(request);
    ASSERT_TRUE(page.ok()) << page.status();
    EXPECT_LE(page->jobs_size(), 2);
    for (const pb::Job& j : page->jobs()) EXPECT_TRUE(listed.insert(j.name()).second);
    request.set_page_token(page->next_page_token());
  } while (!request.page_token().empty());
  EXPECT_EQ(listed, submitted);
  request.set_state(static_cast<pb::JobState>(99));
  EXPECT_THAT(std::string(jobs.ListJobs(request).status().message()), HasSubstr("state"));
}

TEST(ResolveWatchTest, ChecksTheNameAndTheResumePoint) {
  pb::WatchJobRequest request;
  request.set_name("jobs/7");
  request.set_after_sequence(3);
  auto target = Jobs::ResolveWatch(request);
  ASSERT_TRUE(target.ok());
  EXPECT_EQ(target->job_id, 7);
  EXPECT_EQ(target->after_sequence, 3);
  request.set_after_sequence(-1);
  EXPECT_THAT(std::string(Jobs::ResolveWatch(request).status().message()),
              HasSubstr("after_sequence"));
  pb::WatchJobBatchesRequest batches;
  batches.set_name("jobs/07");
  EXPECT_EQ(Jobs::ResolveWatch(batches).status().code(), absl::StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace policy_reuse::server
