// ImportPolicy's client stream: a table of the largest domain imports under
// the default limits and exports back byte for byte; the stream's rules
// (metadata first and only there, one way of sending the table) and its
// total limit give INVALID_ARGUMENT / RESOURCE_EXHAUSTED naming the field.
#include <chrono>
#include <string>
#include <thread>
#include <vector>

#include "common/policy_codec.h"
#include "common/q_table.h"
#include "gtest/gtest.h"
#include "tests/service/test_util.h"

namespace policy_reuse::testing {
namespace {

// A table whose every value differs, so a lost, repeated or reordered chunk
// changes the bytes.
QTable DistinctTable(int num_states) {
  QTable q(num_states);
  for (size_t i = 0; i < q.values().size(); ++i) {
    q.mutable_values()[i] = static_cast<double>(i) * 1e-7 - 0.5;
  }
  return q;
}

// The metadata message for policies/{id} on `domain` with goal (x, y).
pb::ImportPolicyRequest Metadata(const std::string& id, const std::string& domain, int x, int y) {
  pb::ImportPolicyRequest first;
  first.set_policy_id(id);
  first.mutable_policy()->set_domain(domain);
  *first.mutable_policy()->mutable_task() = TaskAt(x, y);
  return first;
}

// `first`, then `data` in chunks of `chunk` bytes.
std::vector<pb::ImportPolicyRequest> Stream(pb::ImportPolicyRequest first, const std::string& data,
                                            size_t chunk) {
  std::vector<pb::ImportPolicyRequest> messages = {std::move(first)};
  for (size_t at = 0; at < data.size(); at += chunk) {
    pb::ImportPolicyRequest m;
    m.set_data(data.substr(at, chunk));
    messages.push_back(std::move(m));
  }
  return messages;
}

class ImportTest : public ServiceTest {};

// Default flags: --max_message_bytes 16 MiB, --max_import_bytes 64 MiB.
TEST_F(ImportTest, ALargestDomainTableImportsAndExportsByteIdentical) {
  ASSERT_TRUE(CreateDomain(*stub_, "huge", OpenMap(1024, 1024)).ok());
  const std::string binary = EncodeQTableBinary(DistinctTable(1024 * 1024));
  ASSERT_GT(binary.size(), size_t{32} << 20);  // Twice the per-message limit.
  pb::Policy imported;
  const grpc::Status s = ImportStream(
      *stub_, Stream(Metadata("huge-table", "domains/huge", 512, 512), binary, 64 << 10),
      &imported);
  ASSERT_TRUE(s.ok()) << s.error_message();
  EXPECT_EQ(imported.name(), "policies/huge-table");
  EXPECT_EQ(imported.num_states(), 1024 * 1024);
  EXPECT_EQ(imported.checksum(), QTableChecksum(binary));
  const std::string exported = ExportBinary(*stub_, imported.name());
  EXPECT_EQ(exported.size(), binary.size());
  EXPECT_TRUE(exported == binary) << "the exported table differs from the imported one";
}

class ImportLimitsTest : public ServiceTest {
 protected:
  ImportLimitsTest() : ServiceTest({"--max_import_bytes=100000", "--max_concurrent_imports=1"}) {}
};

TEST_F(ImportLimitsTest, TheStreamsRulesAndTotalLimitNameTheField) {
  ASSERT_TRUE(CreateDomain(*stub_, "small", OpenMap(40, 40)).ok());  // 1600 states: 51,220 bytes.
  ASSERT_TRUE(CreateDomain(*stub_, "large", OpenMap(60, 60)).ok());  // 3600 states: 115,220 bytes.
  const QTable small = DistinctTable(1600);
  const std::string small_binary = EncodeQTableBinary(small);
  const std::string large_binary = EncodeQTableBinary(DistinctTable(3600));
  struct Case {
    const char* name;
    std::vector<pb::ImportPolicyRequest> messages;
    grpc::StatusCode code;
    const char* part;
  };
  std::vector<Case> cases;
  cases.push_back({"over --max_import_bytes",
                   Stream(Metadata("p", "domains/large", 5, 5), large_binary, 8192),
                   grpc::StatusCode::RESOURCE_EXHAUSTED, "--max_import_bytes"});
  cases.push_back({"empty stream", {}, grpc::StatusCode::INVALID_ARGUMENT, "policy"});
  {
    pb::ImportPolicyRequest no_policy;
    no_policy.set_data(small_binary);
    cases.push_back(
        {"no policy", {no_policy}, grpc::StatusCode::INVALID_ARGUMENT, "policy is unset"});
  }
  {
    auto messages = Stream(Metadata("p", "domains/small", 5, 5), small_binary, 8192);
    messages[2].set_policy_id("other");
    cases.push_back(
        {"metadata in a later message", messages, grpc::StatusCode::INVALID_ARGUMENT, "message 3"});
  }
  {
    auto messages = Stream(Metadata("p", "domains/small", 5, 5), small_binary, 8192);
    messages.insert(messages.begin() + 2, pb::ImportPolicyRequest());
    cases.push_back({"a later message without data", messages, grpc::StatusCode::INVALID_ARGUMENT,
                     "message 3 of the stream has no data"});
  }
  {
    auto first = Metadata("p", "domains/small", 5, 5);
    first.set_format(static_cast<pb::ExportFormat>(99));
    cases.push_back({"unknown format", Stream(first, small_binary, 8192),
                     grpc::StatusCode::INVALID_ARGUMENT, "format is 99"});
  }
  {
    auto first = Metadata("p", "domains/small", 5, 5);
    first.mutable_policy()->mutable_q_table()->set_num_states(1600);
    cases.push_back({"table inline and as data", Stream(first, small_binary, 8192),
                     grpc::StatusCode::INVALID_ARGUMENT, "policy.q_table and data"});
  }
  {
    std::string corrupt = small_binary;
    corrupt[100] ^= 1;
    cases.push_back({"corrupt bytes", Stream(Metadata("p", "domains/small", 5, 5), corrupt, 8192),
                     grpc::StatusCode::INVALID_ARGUMENT, "data (EXPORT_FORMAT_BINARY"});
  }
  cases.push_back(
      {"wrong state count",
       Stream(Metadata("p", "domains/small", 5, 5), EncodeQTableBinary(DistinctTable(1601)), 8192),
       grpc::StatusCode::INVALID_ARGUMENT, "domain has 1600"});
  for (const Case& c : cases) {
    pb::Policy out;
    const grpc::Status s = ImportStream(*stub_, c.messages, &out);
    EXPECT_EQ(s.error_code(), c.code) << c.name << ": " << s.error_message();
    EXPECT_NE(s.error_message().find(c.part), std::string::npos)
        << c.name << ": " << s.error_message();
  }

  // Under the limit, in BINARY and in JSON, any chunking, also all data in
  // the first message.
  pb::Policy binary;
  ASSERT_TRUE(ImportStream(*stub_,
                           Stream(Metadata("bin", "domains/small", 5, 5), small_binary, 1000),
                           &binary)
                  .ok());
  auto whole = Metadata("whole", "domains/small", 5, 5);
  whole.set_data(small_binary);
  pb::Policy in_one;
  ASSERT_TRUE(ImportStream(*stub_, {whole}, &in_one).ok());
  ASSERT_TRUE(CreateDomain(*stub_, "tiny", OpenMap(20, 20)).ok());  // JSON is bigger: 400 states.
  const QTable tiny = DistinctTable(400);
  auto json_first = Metadata("json", "domains/tiny", 5, 5);
  json_first.set_format(pb::EXPORT_FORMAT_JSON);
  pb::Policy json;
  const grpc::Status js =
      ImportStream(*stub_, Stream(json_first, EncodeQTableJson(tiny), 7777), &json);
  ASSERT_TRUE(js.ok()) << js.error_message();
  for (const pb::Policy* p : {&binary, &in_one}) {
    EXPECT_EQ(ExportBinary(*stub_, p->name()), small_binary) << p->name();
  }
  EXPECT_EQ(ExportBinary(*stub_, json.name()), EncodeQTableBinary(tiny));
}

TEST_F(ImportLimitsTest, ConcurrentStreamsAreBounded) {
  ASSERT_TRUE(CreateDomain(*stub_, "small", OpenMap(40, 40)).ok());
  const std::string binary = EncodeQTableBinary(DistinctTable(1600));
  // A first stream that stays open holds the only place. Until its handler
  // runs, a probe may still get in, and if the probe holds the place just
  // then, the first stream is the one refused: then try again.
  std::unique_ptr<grpc::ClientContext> open_context;
  std::unique_ptr<grpc::ClientWriter<pb::ImportPolicyRequest>> open;
  pb::Policy open_response;
  grpc::Status busy;
  for (int attempt = 0; attempt < 5 && busy.error_code() != grpc::StatusCode::RESOURCE_EXHAUSTED;
       ++attempt) {
    if (open != nullptr) {
      open->WritesDone();
      open->Finish();
    }
    open_context = std::make_unique<grpc::ClientContext>();
    open = stub_->ImportPolicy(open_context.get(), &open_response);
    ASSERT_TRUE(open->Write(Metadata("held", "domains/small", 5, 5)));
    for (int i = 0; i < 40 && busy.error_code() != grpc::StatusCode::RESOURCE_EXHAUSTED; ++i) {
      if (i > 0) std::this_thread::sleep_for(std::chrono::milliseconds(50));
      pb::Policy refused;
      busy =
          ImportStream(*stub_,
                       Stream(Metadata("probe-" + std::to_string(attempt) + "-" + std::to_string(i),
                                       "domains/small", 5, 5),
                              binary, 8192),
                       &refused);
    }
  }
  EXPECT_EQ(busy.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED) << busy.error_message();
  EXPECT_NE(busy.error_message().find("--max_concurrent_imports"), std::string::npos)
      << busy.error_message();
  // The first one completes, and frees its place.
  pb::ImportPolicyRequest data;
  data.set_data(binary);
  ASSERT_TRUE(open->Write(data));
  open->WritesDone();
  const grpc::Status held = open->Finish();
  ASSERT_TRUE(held.ok()) << held.error_message();
  pb::Policy second;
  const grpc::Status again = ImportStream(
      *stub_, Stream(Metadata("second", "domains/small", 5, 5), binary, 8192), &second);
  EXPECT_TRUE(again.ok()) << again.error_message();
}

}  // namespace
}  // namespace policy_reuse::testing
