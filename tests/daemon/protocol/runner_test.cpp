// SPDX-License-Identifier: Apache-2.0
// A run from start to stop: the shipped protocols, the cadence grid, prompts that hold a stage, the rig held
// by one run at a time, processing results in the documents, and recovery of a run the daemon died in.
#include "tests/daemon/protocol/runner_fixture.h"

namespace mvhsi::daemon::protocol::testing {
namespace {

using ::testing::ElementsAre;
using ::testing::HasSubstr;

TEST_F(RunnerTest, WholeOcclusionProtocolRunsOnItsCadenceGrid) {
  auto id = start("occlusion");
  ASSERT_TRUE(id.ok()) << id.status();
  const auto docs = finished(*id);
  // Documents: contiguous seq from 1, start first, stop last.
  for (size_t i = 0; i < docs.size(); ++i) EXPECT_EQ(docs[i].seq, i + 1);
  EXPECT_EQ(docs.front().name, doc::kStart);
  EXPECT_EQ(docs.front().body["protocol"]["name"], "occlusion");
  EXPECT_EQ(docs.front().body["subject_id"], "P-0001");
  EXPECT_EQ(docs.front().body["ack_all"], true);
  EXPECT_EQ(docs.back().body["exit_status"], "success");
  EXPECT_EQ(docs.back().body["num_events"]["captures"], 43);
  EXPECT_EQ(named(docs, doc::kEvent).size(), 43u);
  // Every capture started exactly on its slot: stage time 0, 10, 20, … (captures take 2 s).
  std::vector<double> expect;
  for (int i = 0; i < 6; ++i) expect.push_back(10.0 * i);
  const auto baseline = stageTimes(docs, "baseline");
  ASSERT_EQ(baseline.size(), 6u);
  for (size_t i = 0; i < 6; ++i) EXPECT_THAT(baseline[i], NearSeconds(expect[i]));
  EXPECT_EQ(stageTimes(docs, "occlusion").size(), 12u);
  EXPECT_EQ(stageTimes(docs, "reperfusion").size(), 24u);
  for (const char* s : {"baseline", "occlusion", "reperfusion"}) {
    const json end = stageEnd(docs, s);
    EXPECT_EQ(end["outcome"], "complete") << s;
    EXPECT_EQ(end["cadence_kept"], true) << s;
    EXPECT_EQ(end["slots_missed"], 0) << s;
    EXPECT_THAT(end["interval_mean_s"].get<double>(), NearSeconds(10.0)) << s;
  }
  // Protocol time runs on across stages: the reperfusion's first capture is at 60 + 120 s.
  for (const Document& d : named(docs, doc::kEvent)) {
    if (d.body["stage"] == "reperfusion" && d.body["stage_time_s"] == 0.0) {
      EXPECT_THAT(d.body["protocol_time_s"].get<double>(), NearSeconds(180.0));
    }
  }
  // Each stage's prompt was acknowledged by ack_all before the stage started.
  const auto acks = named(docs, doc::kAck);
  ASSERT_EQ(acks.size(), 4u);
  EXPECT_EQ(acks[2].body["via"], "ack_all");
  // The references stage's capture is a reference; the subject captures use it and carry the run's tags.
  const auto taken = rig_->taken();
  ASSERT_EQ(taken.size(), 43u);
  EXPECT_EQ(taken[0].request.kind, CaptureKind::Reference);
  EXPECT_TRUE(taken[0].request.white && taken[0].request.dark);
  EXPECT_EQ(taken[1].request.kind, CaptureKind::Subject);
  EXPECT_EQ(taken[1].request.references_from, "20260101T000000Z-000001");
  EXPECT_EQ(taken[1].request.run_id, *id);
  EXPECT_EQ(taken[1].request.run_stage, "baseline");
  EXPECT_TRUE(taken[1].request.multiview);
  EXPECT_EQ(taken[1].request.mode, SpectralMode::Lctf);
  EXPECT_EQ(rig_->scenes(), (std::vector<std::string>{"finger_occlusion"}));
  EXPECT_TRUE(rig_->holder().empty());  // released at the end
  auto summary = summarize(*id, docs);
  EXPECT_EQ(summary.exit_status, "success");
  EXPECT_EQ(summary.captures, 43);
}

TEST_F(RunnerTest, BloodPhantomTakesThreeCapturesPerRecipeWithItsScene) {
  auto id = start("blood-phantom");
  ASSERT_TRUE(id.ok()) << id.status();
  const auto docs = finished(*id);
  EXPECT_EQ(docs.back().body["exit_status"], "success");
  EXPECT_EQ(named(docs, doc::kEvent).size(), 1u + 7 * 3);
  EXPECT_EQ(named(docs, doc::kPrompt).size(), 8u);
  EXPECT_EQ(rig_->scenes().size(), 7u);
  // As fast as the rig allows: one capture right after the other (2 s each).
  EXPECT_THAT(stageTimes(docs, "recipe-4"), ElementsAre(NearSeconds(0), NearSeconds(2), NearSeconds(4)));
}

TEST_F(RunnerTest, UnacknowledgedPromptHoldsTheStage) {
  auto id = start("occlusion", /*ack_all=*/false);
  ASSERT_TRUE(id.ok()) << id.status();
  ASSERT_TRUE(waitForPrompt(*id, "references"));
  clock_.advance(std::chrono::seconds(1000));
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  EXPECT_TRUE(rig_->taken().empty());
  auto s = runner_->status(*id);
  ASSERT_TRUE(s && s->prompt);
  EXPECT_EQ(s->state, RunState::Running);
  EXPECT_THAT(s->prompt->text, HasSubstr("white reference tile"));
  // A wrong prompt seq is refused, naming the one that waits.
  EXPECT_THAT(messageOf(runner_->acknowledge(*id, 999, "op")), HasSubstr("is not the one waiting"));
  ASSERT_TRUE(runner_->acknowledge(*id, s->prompt->seq, "nurse A").ok());
  ASSERT_TRUE(waitForPrompt(*id, "baseline"));
  EXPECT_EQ(rig_->taken().size(), 1u);  // the reference only: the baseline waits for its prompt
  clock_.advance(std::chrono::seconds(500));
  std::this_thread::sleep_for(std::chrono::milliseconds(20));
  EXPECT_EQ(rig_->taken().size(), 1u);
  for (const char* stage : {"occlusion", "reperfusion"}) {
    ASSERT_TRUE(runner_->acknowledge(*id, 0, "nurse A").ok());
    ASSERT_TRUE(waitForPrompt(*id, stage));
  }
  ASSERT_TRUE(runner_->acknowledge(*id, 0, "nurse A").ok());
  const auto docs = finished(*id);
  EXPECT_EQ(docs.back().body["exit_status"], "success");
  const auto acks = named(docs, doc::kAck);
  ASSERT_EQ(acks.size(), 4u);
  EXPECT_EQ(acks[0].body["by"], "nurse A");
  EXPECT_EQ(acks[0].body["via"], "client");
  EXPECT_THAT(acks[0].body["waited_s"].get<double>(), NearSeconds(1000));
  EXPECT_THAT(acks[1].body["waited_s"].get<double>(), NearSeconds(500));
  // The baseline's clock started at the acknowledgement: its captures are still on the grid.
  EXPECT_THAT(stageTimes(docs, "baseline").front(), NearSeconds(0));
}

TEST_F(RunnerTest, SecondRunIsRefusedNamingTheActiveRun) {
  auto id = start("occlusion", /*ack_all=*/false);
  ASSERT_TRUE(id.ok()) << id.status();
  ASSERT_TRUE(waitForPrompt(*id, "references"));
  EXPECT_EQ(rig_->holder(), *id);
  auto second = start("blood-phantom");
  ASSERT_FALSE(second.ok());
  EXPECT_EQ(second.status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_THAT(messageOf(second.status()), HasSubstr("protocol run " + *id + " (occlusion) is active"));
  ASSERT_TRUE(runner_->abort(*id, "test over", "tester").ok());
  const auto docs = finished(*id);
  EXPECT_EQ(docs.back().body["exit_status"], "abort");
  EXPECT_THAT(docs.back().body["reason"].get<std::string>(), HasSubstr("aborted by tester: test over"));
  EXPECT_TRUE(rig_->holder().empty());
  // Once it has ended, a new run may start.
  auto third = start("blood-phantom");
  ASSERT_TRUE(third.ok()) << third.status();
  EXPECT_EQ(finished(*third).back().body["exit_status"], "success");
}

TEST_F(RunnerTest, AckAllIsRefusedOnARigWithRealDevices) {
  rig_->all_simulated = false;
  auto id = start("occlusion", /*ack_all=*/true);
  ASSERT_FALSE(id.ok());
  EXPECT_EQ(id.status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_THAT(messageOf(id.status()), HasSubstr("simulated rigs only"));
  EXPECT_TRUE(store_->list().empty());
}

// Captures that take longer than the cadence: the grid is kept (no drift), the slots the rig cannot keep are
// missed and reported, and the run still succeeds.
TEST_F(RunnerTest, RigSlowerThanTheCadenceReportsMissedSlotsWithoutDrift) {
  rig_->capture_s = 14;
  auto id = start(parse(R"(schema: mvhsi.protocol/1
name: slow
stages:
  - {name: series, duration_s: 60, cadence_s: 10}
)"));
  ASSERT_TRUE(id.ok()) << id.status();
  const auto docs = finished(*id);
  EXPECT_EQ(docs.back().body["exit_status"], "success");
  // 0 → ends at 14 (slot 10 is 4 s late: taken, within half a cadence), 14 → 28 (slot 20 8 s late: missed),
  // next kept slot 30 → 44 (slot 40, 4 s late), slot 50 missed at 58.
  EXPECT_THAT(stageTimes(docs, "series"),
              ElementsAre(NearSeconds(0), NearSeconds(14), NearSeconds(30), NearSeconds(44)));
  const json end = stageEnd(docs, "series");
  EXPECT_EQ(end["cadence_kept"], false);
  EXPECT_EQ(end["slots_missed"], 2);
  EXPECT_EQ(end["captures_planned"], 6);
  int cadence_warnings = 0;
  for (const Document& d : named(docs, doc::kWarning))
    if (d.body["kind"] == "cadence" && d.body["slots_missed"].get<int>() > 0) {
      ++cadence_warnings;
      EXPECT_THAT(d.body["message"].get<std::string>(), HasSubstr("cannot keep the 10 s cadence"));
    }
  EXPECT_EQ(cadence_warnings, 2);
  EXPECT_EQ(docs.back().body["captures_missed"], 2);
}

// The calendar clock set back an hour during one capture and forward a day during another: the cadence
// runs on monotonic time, so every capture still starts on its 10 s slot, no slot is missed or doubled, and
// no interval comes out negative.
TEST_F(RunnerTest, ACalendarClockJumpKeepsTheCadenceGrid) {
  rig_->on_capture = [this](int n, const CaptureRequest&) {
    if (n == 2) clock_.jumpWall(-std::chrono::hours(1));
    if (n == 4) clock_.jumpWall(std::chrono::hours(24));
  };
  auto id = start(parse(R"(schema: mvhsi.protocol/1
name: jumpy
stages:
  - {name: series, duration_s: 60, cadence_s: 10}
)"));
  ASSERT_TRUE(id.ok()) << id.status();
  const auto docs = finished(*id);
  EXPECT_EQ(docs.back().body["exit_status"], "success");
  EXPECT_THAT(stageTimes(docs, "series"), ElementsAre(NearSeconds(0), NearSeconds(10), NearSeconds(20),
                                                      NearSeconds(30), NearSeconds(40), NearSeconds(50)));
  const json end = stageEnd(docs, "series");
  EXPECT_EQ(end["cadence_kept"], true);
  EXPECT_EQ(end["slots_missed"], 0);
  EXPECT_THAT(end["interval_mean_s"].get<double>(), NearSeconds(10.0));
  // Set back two days, the next run's id still sorts after this one's.
  rig_->on_capture = {};
  clock_.jumpWall(-std::chrono::hours(48));
  auto next = start(parse(R"(schema: mvhsi.protocol/1
name: later
stages:
  - {name: one, count: 1, cadence: fastest}
)"));
  ASSERT_TRUE(next.ok()) << next.status();
  EXPECT_LT(*id, *next);
  EXPECT_EQ(finished(*next).back().body["exit_status"], "success");
}

TEST_F(RunnerTest, ProcessingResultsBecomeEventUpdatesAndTheLiveStatus) {
  rig_->processing = true;
  auto id = start(parse(R"(schema: mvhsi.protocol/1
name: processed
stages:
  - {name: a, count: 3, cadence: fastest}
)"));
  ASSERT_TRUE(id.ok()) << id.status();
  const auto docs = finished(*id);
  const auto updates = named(docs, doc::kEventUpdate);
  ASSERT_EQ(updates.size(), 3u);
  const auto events = named(docs, doc::kEvent);
  for (size_t i = 0; i < 3; ++i) {
    EXPECT_EQ(updates[i].body["event_seq"], events[i].seq);  // the event precedes its update
    EXPECT_GT(updates[i].seq, events[i].seq);
    EXPECT_EQ(updates[i].body["processing"]["state"], "complete");
  }
  EXPECT_NEAR(updates[2].body["rois"]["valid"]["sto2_mean"].get<double>(), 0.53, 1e-9);
  auto s = runner_->status(*id);
  ASSERT_TRUE(s);
  ASSERT_EQ(s->last_rois.size(), 1u);
  EXPECT_EQ(s->last_rois[0].name, "valid");
  EXPECT_NEAR(s->last_rois[0].sto2, 0.53, 1e-9);
}

// A client cancelled the processing of one of the run's captures (CancelProcessing): its event_update says
// so, and a warning names it, so the report does not pass it over.
TEST_F(RunnerTest, AClientsCancelOfARunCaptureIsInTheRunsDocuments) {
  rig_->processing = true;
  rig_->processed_as = [](int n, const std::string& id) {
    ProcessingResult r{id, "complete", "", nlohmann::json::object()};
    r.results["oximetry"] = {{"mean_sto2", 0.5}, {"mean_thb_uM_cm", 40.0}};
    if (n == 2) r = {id, "cancelled", "cancelled by the operator: wrong site", nlohmann::json::object()};
    return r;
  };
  auto id = start(parse(R"(schema: mvhsi.protocol/1
name: processed
stages:
  - {name: a, count: 3, cadence: fastest}
)"));
  ASSERT_TRUE(id.ok()) << id.status();
  const auto docs = finished(*id);
  EXPECT_EQ(docs.back().body["exit_status"], "success");
  const auto updates = named(docs, doc::kEventUpdate);
  ASSERT_EQ(updates.size(), 3u);
  EXPECT_EQ(updates[1].body["processing"]["state"], "cancelled");
  EXPECT_EQ(updates[1].body["processing"]["error"], "cancelled by the operator: wrong site");
  const auto warnings = named(docs, doc::kWarning);
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_EQ(warnings[0].body["kind"], "processing_cancelled");
  EXPECT_EQ(warnings[0].body["by"], "client");
  EXPECT_EQ(warnings[0].body["captures"], json::array({updates[1].body["capture_id"]}));
  EXPECT_THAT(warnings[0].body["message"].get<std::string>(), HasSubstr("wrong site"));
}

// An aborted run cancels the processing still pending through the same path as a client, and says so.
TEST_F(RunnerTest, AbortedRunCancelsItsPendingProcessingAndSaysSo) {
  rig_->processing = true;
  rig_->processed_as = [](int, const std::string& id) {
    return ProcessingResult{id, "", "", nlohmann::json::object()};  // still processing
  };
  rig_->on_capture = [&](int n, const CaptureRequest&) {
    if (n == 2) (void)runner_->abort("", "subject unwell", "nurse A");
  };
  auto id = start(parse(R"(schema: mvhsi.protocol/1
name: processed
stages:
  - {name: a, count: 3, cadence: fastest}
)"));
  ASSERT_TRUE(id.ok()) << id.status();
  const auto docs = finished(*id);
  EXPECT_EQ(docs.back().body["exit_status"], "abort");
  const auto events = named(docs, doc::kEvent);
  ASSERT_EQ(events.size(), 2u);
  const std::vector<std::string> pending = {events[0].body["capture_id"]};  // the aborted one has none
  EXPECT_EQ(rig_->cancelled(), pending);
  const auto warnings = named(docs, doc::kWarning);
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_EQ(warnings[0].body["kind"], "processing_cancelled");
  EXPECT_EQ(warnings[0].body["by"], "run");
  EXPECT_EQ(warnings[0].body["captures"], json(pending));
  EXPECT_THAT(warnings[0].body["message"].get<std::string>(), HasSubstr("was aborted"));
}

// kill -9: documents up to the last one written stay; at the next start-up the run gets its stop, "fail".
TEST_F(RunnerTest, RunInterruptedByTheDaemonDyingIsMarkedFailedWithItsDocumentsIntact) {
  const std::string id = makeRunId(clock_.wallNow());
  {
    auto log = RunLog::create(*store_, id, "schema: mvhsi.protocol/1\n", clock_, clock_.now());
    ASSERT_TRUE(log.ok()) << log.status();
    ASSERT_TRUE(
        (*log)->append(doc::kStart, {{"protocol", {{"name", "occlusion"}}}, {"subject_id", "P-9"}}).ok());
    clock_.advance(std::chrono::seconds(30));
    ASSERT_TRUE((*log)->append(doc::kEvent, {{"capture_id", "c1"}, {"stage", "baseline"}}).ok());
  }
  auto recovered = recoverInterruptedRuns(*store_, clock_);
  ASSERT_TRUE(recovered.ok()) << recovered.status();
  EXPECT_THAT(*recovered, ElementsAre(id));
  auto docs = store_->read(id);
  ASSERT_TRUE(docs.ok());
  ASSERT_EQ(docs->size(), 3u);
  EXPECT_EQ((*docs)[1].body["capture_id"], "c1");
  EXPECT_EQ(docs->back().name, doc::kStop);
  EXPECT_EQ(docs->back().body["exit_status"], "fail");
  EXPECT_THAT(docs->back().body["reason"].get<std::string>(), HasSubstr("the daemon stopped during the run"));
  const RunSummary s = summarize(id, *docs);
  EXPECT_EQ(s.exit_status, "fail");
  EXPECT_EQ(s.captures, 1);
  // A second start-up finds nothing more to recover.
  EXPECT_TRUE(recoverInterruptedRuns(*store_, clock_)->empty());
}

}  // namespace
}  // namespace mvhsi::daemon::protocol::testing
