// SPDX-License-Identifier: Apache-2.0
// Interruptions of a run: pause deferred to the next safe point and the cadence kept across it, pause in a
// stage that cannot be resumed, stop and abort, and each suspender tripping and clearing.
#include "tests/daemon/protocol/runner_fixture.h"

namespace mvhsi::daemon::protocol::testing {
namespace {

using ::testing::ElementsAre;
using ::testing::HasSubstr;

// Paused while the baseline's 3rd capture runs: the pause waits for the capture to end, the stage clock is
// held for the 100 s of the pause, and the remaining captures stay on the stage's 10 s grid.
TEST_F(RunnerTest, PauseInBaselineThenResumeKeepsTheCadence) {
  rig_->on_capture = [&](int n, const CaptureRequest& r) {
    if (n == 4) {  // the reference, then the baseline's 3rd
      EXPECT_EQ(r.run_stage, "baseline");
      EXPECT_TRUE(runner_->pause("", "subject sneezed", "nurse A").ok());
    }
  };
  auto id = start("occlusion");
  ASSERT_TRUE(id.ok()) << id.status();
  ASSERT_TRUE(eventually([&] { return rig_->taken().size() >= 4; }));
  ASSERT_TRUE(waitForState(*id, RunState::Paused));
  EXPECT_TRUE(rig_->sceneHeld());  // the simulated subject waits with the run
  clock_.advance(std::chrono::seconds(100));
  std::this_thread::sleep_for(std::chrono::milliseconds(20));
  EXPECT_EQ(rig_->taken().size(), 4u);  // nothing is taken while paused
  auto s = runner_->status(*id);
  ASSERT_TRUE(s);
  EXPECT_EQ(s->stage, "baseline");
  EXPECT_THAT(s->stage_elapsed_s, NearSeconds(22));  // the 3rd capture (20 s) took 2 s; the pause is held
  EXPECT_FALSE(runner_->pause(*id, "", "x").ok());   // already paused
  ASSERT_TRUE(runner_->resume(*id, "nurse A").ok());
  const auto docs = finished(*id);
  EXPECT_EQ(docs.back().body["exit_status"], "success");
  EXPECT_THAT(stageTimes(docs, "baseline"), ElementsAre(NearSeconds(0), NearSeconds(10), NearSeconds(20),
                                                        NearSeconds(30), NearSeconds(40), NearSeconds(50)));
  const json end = stageEnd(docs, "baseline");
  EXPECT_EQ(end["cadence_kept"], true);
  EXPECT_THAT(end["held_s"].get<double>(), NearSeconds(100));
  EXPECT_THAT(end["active_s"].get<double>(), NearSeconds(60));
  // The 4th baseline capture ran 10 s of stage time and 110 s of run time after the 3rd.
  const auto taken = rig_->taken();
  EXPECT_THAT(taken[4].at_s - taken[3].at_s, NearSeconds(110));
  EXPECT_EQ(interruption(docs, "pause_requested")["by"], "nurse A");
  const json pause = interruption(docs, "pause");
  EXPECT_EQ(pause["reason"], "subject sneezed");
  EXPECT_EQ(pause["resumable"], true);
  EXPECT_THAT(interruption(docs, "resume")["paused_s"].get<double>(), NearSeconds(100));
  EXPECT_EQ(named(docs, doc::kEvent).size(), 43u);
}

TEST_F(RunnerTest, PauseDuringOcclusionAbortsTheRunWithTheReason) {
  rig_->on_capture = [&](int, const CaptureRequest& r) {
    if (r.run_stage == "occlusion") (void)runner_->pause("", "operator pressed pause", "nurse B");
  };
  auto id = start("occlusion");
  ASSERT_TRUE(id.ok()) << id.status();
  const auto docs = finished(*id);
  EXPECT_EQ(docs.back().body["exit_status"], "abort");
  const std::string reason = docs.back().body["reason"];
  EXPECT_THAT(reason, HasSubstr("paused by nurse B during stage 'occlusion', which cannot be resumed"));
  EXPECT_THAT(reason, HasSubstr("operator pressed pause"));
  EXPECT_EQ(stageTimes(docs, "occlusion").size(), 1u);  // the capture that was running finished
  EXPECT_TRUE(stageTimes(docs, "reperfusion").empty());
  EXPECT_EQ(interruption(docs, "pause")["resumable"], false);
  EXPECT_EQ(stageEnd(docs, "occlusion")["outcome"], "abort");
  EXPECT_TRUE(rig_->holder().empty());
}

// Before a non-resumable stage has started (its prompt waits) its clock is not running: pausing is allowed.
TEST_F(RunnerTest, PauseAtTheOcclusionPromptIsAllowed) {
  auto id = start("occlusion", /*ack_all=*/false);
  ASSERT_TRUE(id.ok()) << id.status();
  for (const char* stage : {"references", "baseline"}) {
    ASSERT_TRUE(waitForPrompt(*id, stage));
    ASSERT_TRUE(runner_->acknowledge(*id, 0, "op").ok());
  }
  ASSERT_TRUE(waitForPrompt(*id, "occlusion"));
  ASSERT_TRUE(runner_->pause(*id, "cuff leaks", "op").ok());
  ASSERT_TRUE(waitForState(*id, RunState::Paused));
  ASSERT_TRUE(runner_->resume(*id, "op").ok());
  ASSERT_TRUE(waitForPrompt(*id, "occlusion"));
  ASSERT_TRUE(eventually([&] { return state(*id) == RunState::Running; }));
  ASSERT_TRUE(runner_->acknowledge(*id, 0, "op").ok());
  ASSERT_TRUE(waitForPrompt(*id, "reperfusion"));
  ASSERT_TRUE(runner_->acknowledge(*id, 0, "op").ok());
  const auto docs = finished(*id);
  EXPECT_EQ(docs.back().body["exit_status"], "success");
  EXPECT_EQ(stageTimes(docs, "occlusion").size(), 12u);
}

TEST_F(RunnerTest, StopEndsTheRunAsSuccessAfterTheCurrentCapture) {
  rig_->on_capture = [&](int n, const CaptureRequest&) {
    if (n == 3) (void)runner_->stop("", "enough data", "nurse A");
  };
  auto id = start("occlusion");
  ASSERT_TRUE(id.ok()) << id.status();
  const auto docs = finished(*id);
  EXPECT_EQ(docs.back().body["exit_status"], "success");
  EXPECT_THAT(docs.back().body["reason"].get<std::string>(), HasSubstr("stopped by nurse A: enough data"));
  const auto events = named(docs, doc::kEvent);
  ASSERT_EQ(events.size(), 3u);
  EXPECT_EQ(events.back().body["state"], "complete");
  EXPECT_EQ(rig_->taken().size(), 3u);
}

TEST_F(RunnerTest, AbortCutsTheRunningCaptureShort) {
  rig_->on_capture = [&](int n, const CaptureRequest&) {
    if (n == 2) (void)runner_->abort("", "subject unwell", "nurse A");
  };
  auto id = start("occlusion");
  ASSERT_TRUE(id.ok()) << id.status();
  const auto docs = finished(*id);
  EXPECT_EQ(docs.back().body["exit_status"], "abort");
  const auto events = named(docs, doc::kEvent);
  ASSERT_EQ(events.size(), 2u);
  EXPECT_EQ(events.back().body["state"], "aborted");
}

constexpr const char* kSuspendable = R"(schema: mvhsi.protocol/1
name: suspendable
suspenders:
  device_lost: {check_interval_s: 2}
  ambient_light: {trip_dn: 150, resume_dn: 100, exposure_s: 0.1, check_interval_s: 2}
  motion: {trip_px: 3, resume_px: 1, settle_count: 2, check_interval_s: 2}
stages:
  - name: series
    duration_s: 50
    cadence_s: 10
    suspenders: [device_lost, ambient_light, motion]
)";

// Light reaches the CCD before the 3rd capture: the run suspends (the stage clock held), re-checks every 2 s
// and resumes only below the resume threshold (hysteresis), then keeps the grid.
TEST_F(RunnerTest, AmbientLightSuspendsAndResumesBelowTheResumeThreshold) {
  std::atomic<int> probes_at_trip{-1};
  rig_->on_capture = [&](int n, const CaptureRequest&) {
    if (n == 2) {
      rig_->dark_dn = 400;
      probes_at_trip = rig_->darkProbes();
    }
  };
  auto id = start(parse(kSuspendable));
  ASSERT_TRUE(id.ok()) << id.status();
  ASSERT_TRUE(waitForState(*id, RunState::Suspended));
  EXPECT_THAT(runner_->status(*id)->suspension, HasSubstr("ambient light"));
  rig_->dark_dn = 120;  // below trip, not below resume: stays suspended
  ASSERT_TRUE(eventually([&] { return rig_->darkProbes() > probes_at_trip + 3; }));
  EXPECT_EQ(state(*id), RunState::Suspended);
  rig_->dark_dn = 20;
  const auto docs = finished(*id);
  EXPECT_EQ(docs.back().body["exit_status"], "success");
  const json sus = interruption(docs, "suspend");
  EXPECT_EQ(sus["suspender"], "ambient_light");
  EXPECT_THAT(sus["reason"].get<std::string>(), HasSubstr("reads 400.0 DN, above 150.0 DN"));
  EXPECT_EQ(sus["stage_clock"], "held");
  const json un = interruption(docs, "unsuspend");
  EXPECT_THAT(un["detail"].get<std::string>(), HasSubstr("resumes below 100.0 DN"));
  EXPECT_GT(un["suspended_s"].get<double>(), 0);
  EXPECT_THAT(stageTimes(docs, "series"), ElementsAre(NearSeconds(0), NearSeconds(10), NearSeconds(20),
                                                      NearSeconds(30), NearSeconds(40)));
  EXPECT_GT(stageEnd(docs, "series")["held_s"].get<double>(), 0);
}

TEST_F(RunnerTest, SubjectMotionSuspendsUntilTheSubjectIsStillAgain) {
  rig_->on_capture = [&](int n, const CaptureRequest&) {
    if (n == 2) rig_->shift_px = 8;  // the hand moved between two probes
  };
  auto id = start(parse(kSuspendable));
  ASSERT_TRUE(id.ok()) << id.status();
  const auto docs = finished(*id);
  EXPECT_EQ(docs.back().body["exit_status"], "success");
  const json sus = interruption(docs, "suspend");
  EXPECT_EQ(sus["suspender"], "motion");
  EXPECT_THAT(sus["reason"].get<std::string>(), HasSubstr("subject motion: the subject moved"));
  // Still from then on: two still probes in a row clear it.
  EXPECT_THAT(interruption(docs, "unsuspend")["detail"].get<std::string>(), HasSubstr("still for 2 of 2"));
  EXPECT_EQ(stageTimes(docs, "series").size(), 5u);
}

TEST_F(RunnerTest, LostDeviceSuspendsUntilItAnswersAgain) {
  rig_->on_capture = [&](int n, const CaptureRequest&) {
    if (n == 1) rig_->lost_checks = 3;  // unplugged: the trip check and two re-checks find it gone
  };
  auto id = start(parse(kSuspendable));
  ASSERT_TRUE(id.ok()) << id.status();
  const auto docs = finished(*id);
  EXPECT_EQ(docs.back().body["exit_status"], "success");
  const json sus = interruption(docs, "suspend");
  EXPECT_EQ(sus["suspender"], "device_lost");
  EXPECT_THAT(sus["reason"].get<std::string>(), HasSubstr("ccd is lost"));
  const json un = interruption(docs, "unsuspend");
  EXPECT_THAT(un["detail"].get<std::string>(), HasSubstr("every device the stage needs answers again"));
  EXPECT_THAT(un["suspended_s"].get<double>(), NearSeconds(6));  // three 2 s checks
  EXPECT_EQ(stageTimes(docs, "series").size(), 5u);
}

// Probing takes time on a real rig (a dark frame, a motion frame): the first probes come before the stage's
// clock starts and the later ones in the wait between slots, so no slot is late.
TEST_F(RunnerTest, SuspenderProbesDoNotMakeSlotsLate) {
  rig_->probe_s = 1.5;
  auto id = start(parse(kSuspendable));
  ASSERT_TRUE(id.ok()) << id.status();
  const auto docs = finished(*id);
  EXPECT_THAT(stageTimes(docs, "series"), ElementsAre(NearSeconds(0), NearSeconds(10), NearSeconds(20),
                                                      NearSeconds(30), NearSeconds(40)));
  for (const Document& d : named(docs, doc::kEvent))
    EXPECT_THAT(d.body["late_s"].get<double>(), NearSeconds(0));
  EXPECT_TRUE(named(docs, doc::kWarning).empty());
}

// A non-resumable stage does not hold its clock while suspended: the captures due meanwhile are missed.
TEST_F(RunnerTest, SuspensionInANonResumableStageMissesTheSlotsDueMeanwhile) {
  std::string text = kSuspendable;
  text.replace(text.find("    cadence_s: 10\n"), 18, "    cadence_s: 10\n    resumable: false\n");
  rig_->on_capture = [&](int n, const CaptureRequest&) {
    if (n == 1) rig_->lost_checks = 13;  // gone for 24 s of checks
  };
  auto id = start(parse(text));
  ASSERT_TRUE(id.ok()) << id.status();
  const auto docs = finished(*id);
  EXPECT_EQ(docs.back().body["exit_status"], "success");
  EXPECT_EQ(interruption(docs, "suspend")["stage_clock"], "running (captures due meanwhile are missed)");
  const auto times = stageTimes(docs, "series");
  ASSERT_FALSE(times.empty());
  EXPECT_THAT(times.front(), NearSeconds(0));
  EXPECT_LT(times.size(), 5u);
  EXPECT_GT(stageEnd(docs, "series")["slots_missed"].get<int>(), 0);
  for (double t : times) EXPECT_THAT(std::fmod(t, 10.0), NearSeconds(0)) << t;  // the grid is kept
}

}  // namespace
}  // namespace mvhsi::daemon::protocol::testing
