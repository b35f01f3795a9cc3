// Unit tests of prclient's local logic: argument parsing, Q table files,
// table layout and the progress display. No server involved.
#include <bit>
#include <cmath>
#include <limits>
#include <sstream>
#include <string>

#include "client/describe.h"
#include "client/names.h"
#include "client/output.h"
#include "client/progress.h"
#include "client/qtable_file.h"
#include "gtest/gtest.h"

namespace prclient {
namespace {

namespace pb = ::policyreuse::v1;

// --- names ---------------------------------------------------------------

TEST(NamesTest, NormalizesIdsAndFullNames) {
  EXPECT_EQ(*NormalizeName(kDomains, "office"), "domains/office");
  EXPECT_EQ(*NormalizeName(kDomains, "domains/office"), "domains/office");
  EXPECT_EQ(*NormalizeName(kPolicies, "p1"), "policies/p1");
  EXPECT_EQ(*NormalizeName(kJobs, "jobs/12"), "jobs/12");
}

TEST(NamesTest, RejectsOtherCollectionsAndEmptyIds) {
  EXPECT_FALSE(NormalizeName(kDomains, "policies/p1").ok());
  EXPECT_FALSE(NormalizeName(kJobs, "").ok());
  EXPECT_FALSE(NormalizeName(kJobs, "jobs/").ok());
  EXPECT_FALSE(NormalizeName(kJobs, "a/b").ok());
}

TEST(NamesTest, IdOf) {
  EXPECT_EQ(IdOf("policies/p1"), "p1");
  EXPECT_EQ(IdOf("p1"), "p1");
}

TEST(NamesTest, ParsesCells) {
  absl::StatusOr<pb::Cell> cell = ParseCell("12,15");
  ASSERT_TRUE(cell.ok());
  EXPECT_EQ(cell->x(), 12);
  EXPECT_EQ(cell->y(), 15);
  cell = ParseCell(" 3 , 4 ");
  ASSERT_TRUE(cell.ok());
  EXPECT_EQ(cell->x(), 3);
  EXPECT_EQ(cell->y(), 4);
  EXPECT_FALSE(ParseCell("12").ok());
  EXPECT_FALSE(ParseCell("12,15,1").ok());
  EXPECT_FALSE(ParseCell("a,b").ok());
  EXPECT_FALSE(ParseCell("").ok());
}

TEST(NamesTest, ParsesTasksAndFormatsThem) {
  absl::StatusOr<pb::Task> task = ParseTask({"12,15", "13,15"});
  ASSERT_TRUE(task.ok());
  ASSERT_EQ(task->goals_size(), 2);
  EXPECT_EQ(FormatTask(*task), "12,15;13,15");
  EXPECT_FALSE(ParseTask({"12,15", "x"}).ok());
}

TEST(NamesTest, ParsesLabels) {
  auto labels = ParseLabels({"room=b", "empty=", "eq=a=b"});
  ASSERT_TRUE(labels.ok());
  EXPECT_EQ(labels->at("room"), "b");
  EXPECT_EQ(labels->at("empty"), "");
  EXPECT_EQ(labels->at("eq"), "a=b");
  EXPECT_FALSE(ParseLabels({"novalue"}).ok());
  EXPECT_FALSE(ParseLabels({"=v"}).ok());
  EXPECT_FALSE(ParseLabels({"k=1", "k=2"}).ok());
}

TEST(NamesTest, ParsesJobStates) {
  EXPECT_EQ(*ParseJobState("queued"), pb::JOB_STATE_QUEUED);
  EXPECT_EQ(*ParseJobState("Running"), pb::JOB_STATE_RUNNING);
  EXPECT_EQ(*ParseJobState("CANCELLED"), pb::JOB_STATE_CANCELLED);
  EXPECT_EQ(*ParseJobState("JOB_STATE_FAILED"), pb::JOB_STATE_FAILED);
  EXPECT_FALSE(ParseJobState("unspecified").ok());
  EXPECT_FALSE(ParseJobState("job_state_unspecified").ok());
  // For people: without the prefix; a value from a newer server still shows.
  EXPECT_EQ(StateName(pb::JOB_STATE_SUCCEEDED), "SUCCEEDED");
  EXPECT_EQ(StateName(static_cast<pb::JobState>(42)), "STATE_42");
  EXPECT_EQ(PhaseName(pb::PHASE_REUSE), "REUSE");
  pb::Status error;
  error.set_code(15);
  error.set_message("the stored job does not parse");
  EXPECT_EQ(ErrorText(error), "DATA_LOSS: the stored job does not parse");
  EXPECT_FALSE(ParseJobState("done").ok());
}

// --- qtable_file -----------------------------------------------------------

void PutU32(std::string& out, uint32_t v) {
  for (int i = 0; i < 4; ++i) out.push_back(static_cast<char>((v >> (8 * i)) & 0xff));
}

// The binary form, written independently of the decoder under test.
std::string EncodeBinary(uint32_t num_states, const std::vector<double>& values,
                         uint32_t version = 1, uint32_t num_actions = 4) {
  std::string out = "PRQT";
  PutU32(out, version);
  PutU32(out, num_states);
  PutU32(out, num_actions);
  for (double v : values) {
    const auto bits = std::bit_cast<uint64_t>(v);
    for (int i = 0; i < 8; ++i) out.push_back(static_cast<char>((bits >> (8 * i)) & 0xff));
  }
  PutU32(out, Crc32(out));
  return out;
}

TEST(QTableFileTest, Crc32MatchesZlib) {
  // The standard check value of CRC-32/ISO-HDLC.
  EXPECT_EQ(Crc32("123456789"), 0xCBF43926u);
  EXPECT_EQ(Crc32(""), 0u);
}

TEST(QTableFileTest, DecodesBinary) {
  const std::vector<double> values = {0, 1, 2, 3, -0.5, 0.25, 1e-300, 7};
  absl::StatusOr<pb::QTable> q = DecodeQTableFile(EncodeBinary(2, values));
  ASSERT_TRUE(q.ok()) << q.status();
  EXPECT_EQ(q->num_states(), 2);
  ASSERT_EQ(q->values_size(), 8);
  for (int i = 0; i < 8; ++i) EXPECT_EQ(q->values(i), values[i]);
}

TEST(QTableFileTest, RejectsBadBinary) {
  const std::vector<double> values(8, 0.5);
  std::string good = EncodeBinary(2, values);
  std::string corrupt = good;
  corrupt[20] ^= 1;
  EXPECT_EQ(DecodeQTableFile(corrupt).status().code(), absl::StatusCode::kDataLoss);
  EXPECT_FALSE(DecodeQTableFile(good.substr(0, good.size() - 1)).ok());
  EXPECT_FALSE(DecodeQTableFile(EncodeBinary(2, values, /*version=*/2)).ok());
  EXPECT_FALSE(DecodeQTableFile(EncodeBinary(2, std::vector<double>(6, 0), 1, 3)).ok());
  EXPECT_FALSE(DecodeQTableFile(EncodeBinary(0, {})).ok());
  EXPECT_FALSE(
      DecodeQTableFile(EncodeBinary(1, {0, std::numeric_limits<double>::quiet_NaN(), 0, 0})).ok());
  EXPECT_FALSE(DecodeQTableFile("PRQ").ok());
  EXPECT_FALSE(DecodeQTableFile("").ok());
}

TEST(QTableFileTest, DecodesJson) {
  absl::StatusOr<pb::QTable> q = DecodeQTableFile(
      "  \n{\"format\":\"policy-reuse/q-table\",\"version\":1,\"num_states\":2,"
      "\"num_actions\":4,\"q\":[[0,1,2,3],[4.5,-5,6e-3,7]],\"greedy\":\"WN\"}");
  ASSERT_TRUE(q.ok()) << q.status();
  EXPECT_EQ(q->num_states(), 2);
  ASSERT_EQ(q->values_size(), 8);
  EXPECT_EQ(q->values(4), 4.5);
  EXPECT_EQ(q->values(6), 6e-3);
}

TEST(QTableFileTest, RejectsBadJson) {
  const std::string head = "{\"format\":\"policy-reuse/q-table\",\"version\":1,";
  EXPECT_FALSE(DecodeQTableFile("{").ok());
  EXPECT_FALSE(DecodeQTableFile("{\"version\":1,\"q\":[[0,0,0,0]]}").ok());
  EXPECT_FALSE(DecodeQTableFile(head + "\"q\":[]}").ok());
  EXPECT_FALSE(DecodeQTableFile(head + "\"q\":[[0,0,0]]}").ok());
  EXPECT_FALSE(DecodeQTableFile(head + "\"q\":[[0,0,0,\"x\"]]}").ok());
  EXPECT_FALSE(DecodeQTableFile(head + "\"num_states\":2,\"q\":[[0,0,0,0]]}").ok());
  EXPECT_FALSE(DecodeQTableFile(head + "\"num_actions\":5,\"q\":[[0,0,0,0]]}").ok());
  EXPECT_TRUE(DecodeQTableFile(head + "\"q\":[[0,0,0,0]]}").ok());
}

// --- output ------------------------------------------------------------------

TEST(OutputTest, TableAlignsColumnsWithoutTrailingBlanks) {
  Table table({"NAME", "STATE", "X"});
  table.AddRow({"jobs/1", "RUNNING", ""});
  table.AddRow({"jobs/100", "QUEUED", "y"});
  std::ostringstream out;
  table.Print(out);
  EXPECT_EQ(out.str(),
            "NAME       STATE     X\n"
            "jobs/1     RUNNING\n"
            "jobs/100   QUEUED    y\n");
}

TEST(OutputTest, DetailsIndentContinuationLines) {
  Details details;
  details.Add("Name", "domains/x");
  details.Add("Map", "###\n#.#");
  std::ostringstream out;
  details.Print(out);
  EXPECT_EQ(out.str(),
            "Name:  domains/x\n"
            "Map:   ###\n"
            "       #.#\n");
}

TEST(OutputTest, JsonPrintsDefaultsAndItems) {
  pb::Job job;
  job.set_name("jobs/1");
  const std::string json = ToJsonLine(job);
  EXPECT_NE(json.find("\"name\":\"jobs/1\""), std::string::npos) << json;
  EXPECT_NE(json.find("\"state\":\"JOB_STATE_UNSPECIFIED\""), std::string::npos) << json;
  EXPECT_NE(json.find("\"lastSequence\":\"0\""), std::string::npos) << json;
  const std::string items = ToJsonItems({&job, &job}, "tok");
  EXPECT_NE(items.find("\"items\": ["), std::string::npos) << items;
  EXPECT_NE(items.find("\"nextPageToken\": \"tok\""), std::string::npos) << items;
  EXPECT_EQ(ToJsonItems({}, ""), "{\n  \"items\": []\n}");
}

// --- progress ----------------------------------------------------------------

pb::JobEvent Trial(int trial, pb::Phase phase, const std::string& candidate) {
  pb::JobEvent event;
  event.set_job("jobs/1");
  event.set_sequence(trial + 10);
  pb::TrialEvent* t = event.mutable_trial();
  t->set_trial(trial);
  t->set_phase(phase);
  t->set_candidate_policy(candidate);
  t->set_gain(0.5);
  t->set_average_gain(0.25);
  return event;
}

TEST(ProgressTest, PlainLinesEveryNTrialsAndOnPhaseChanges) {
  std::ostringstream out;
  ProgressDisplay display(out, {.live = false, .trials_total = 300, .plain_every = 100});
  for (int i = 1; i <= 300; ++i) {
    display.OnEvent(Trial(i, i <= 150 ? pb::PHASE_SELECTION : pb::PHASE_REUSE, "policies/a"));
  }
  display.Finish();
  EXPECT_EQ(out.str(),
            "trial 1/300  SELECTION  policies/a  gain 0.5000  avg 0.2500\n"
            "trial 100/300  SELECTION  policies/a  gain 0.5000  avg 0.2500\n"
            "trial 151/300  REUSE  policies/a  gain 0.5000  avg 0.2500\n"
            "trial 200/300  REUSE  policies/a  gain 0.5000  avg 0.2500\n"
            "trial 300/300  REUSE  policies/a  gain 0.5000  avg 0.2500\n");
}

TEST(ProgressTest, PlainShowsScoresSelectionAndStates) {
  std::ostringstream out;
  ProgressDisplay display(out, {.live = false, .trials_total = 10});
  pb::JobEvent event;
  event.set_job("jobs/1");
  event.mutable_state_change()->set_state(pb::JOB_STATE_RUNNING);
  display.OnEvent(event);
  event.mutable_candidate_scored()->set_policy("policies/a");
  event.mutable_candidate_scored()->set_similarity(0.125);
  event.mutable_candidate_scored()->set_trials(5);
  display.OnEvent(event);
  event.mutable_selected()->set_policy("policies/a");
  event.mutable_selected()->set_similarity(0.125);
  display.OnEvent(event);
  event.mutable_state_change()->set_state(pb::JOB_STATE_FAILED);
  event.mutable_state_change()->set_reason("boom");
  display.OnEvent(event);
  EXPECT_EQ(out.str(),
            "jobs/1: RUNNING\n"
            "candidate policies/a  W=0.1250  (5 trials)\n"
            "selected policies/a  W=0.1250\n"
            "jobs/1: FAILED (boom)\n");
}

TEST(ProgressTest, LiveRedrawsOneLineWithABar) {
  std::ostringstream out;
  ProgressDisplay display(
      out, {.live = true, .trials_total = 4, .redraw_interval = std::chrono::milliseconds(0)});
  display.OnEvent(Trial(1, pb::PHASE_SCRATCH, ""));
  display.OnEvent(Trial(2, pb::PHASE_SCRATCH, ""));
  pb::JobEvent note;
  note.set_job("jobs/1");
  note.mutable_state_change()->set_state(pb::JOB_STATE_SUCCEEDED);
  display.OnEvent(note);
  const std::string text = out.str();
  EXPECT_NE(text.find("\r[######..................]  25%  1/4  SCRATCH  gain 0.5000  avg 0.2500"),
            std::string::npos)
      << text;
  EXPECT_NE(text.find("\r[############............]  50%  2/4"), std::string::npos) << text;
  // The final state of the live line stays above the verdict.
  EXPECT_LT(text.rfind("2/4"), text.find("jobs/1: SUCCEEDED")) << text;
}

TEST(ProgressTest, LiveThrottlesRedraws) {
  std::ostringstream out;
  ProgressDisplay display(
      out, {.live = true, .trials_total = 1000, .redraw_interval = std::chrono::hours(1)});
  for (int i = 1; i <= 1000; ++i) display.OnEvent(Trial(i, pb::PHASE_SCRATCH, ""));
  const std::string text = out.str();
  // The first trial (a phase change) and the last one only.
  size_t redraws = 0;
  for (char c : text) redraws += c == '\r';
  EXPECT_EQ(redraws, 2u) << text;
}

}  // namespace
}  // namespace prclient
