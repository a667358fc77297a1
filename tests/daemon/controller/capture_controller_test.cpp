// SPDX-License-Identifier: Apache-2.0
// The capture controller without gRPC: request limits before anything exists, references, near-duplicate
// bands, the capture slot against property writes and scene loads, reprocessing and watching finished
// captures, the capture list against oversized rows of older versions.
#include "daemon/controller/capture_controller.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <future>
#include <thread>

#include "daemon/controller/capture_query.h"
#include "daemon/controller/request_checks.h"
#include "tests/daemon/daemon_fixture.h"

namespace mvhsi::daemon {
namespace {

using testing::EventLog;
using ::testing::HasSubstr;
using Type = DaemonEvent::Type;
namespace fs = std::filesystem;

class CaptureControllerTest : public testing::DaemonFixture {
 protected:
  Status startError(const CaptureRequest& r) {
    uint64_t token = 0;
    auto id = controller_->start(r, true, {}, &token);
    EXPECT_FALSE(id.ok()) << "started " << *id;
    return id.status();
  }
  int capturesOnDisk() const { return int(store_->listCaptures().size()); }
};

struct BadField {
  std::string name;
  void (*set)(CaptureRequest&);
  std::string message;  // what the refusal says
};

TEST_F(CaptureControllerTest, BadTextFieldsAreRefusedBeforeAnyCaptureExists) {
  const std::vector<BadField> cases = {
      {"subject_id NUL", [](CaptureRequest& r) { r.subject_id = std::string("P-1\0x", 5); },
       "subject_id contains the control character 0x00 at byte 3"},
      {"subject_id long", [](CaptureRequest& r) { r.subject_id = std::string(65, 'p'); },
       "subject_id is 65 bytes long; at most 64 bytes are allowed"},
      {"session_id newline", [](CaptureRequest& r) { r.session_id = "S1\nS2"; },
       "session_id contains the control character 0x0a"},
      {"notes 4 KiB + 1", [](CaptureRequest& r) { r.notes = std::string(4097, 'n'); },
       "notes is 4097 bytes long; at most 4096 bytes are allowed"},
      {"notes escape", [](CaptureRequest& r) { r.notes = "left heel\x1b[2J"; },
       "notes contains the control character 0x1b"},
      {"notes bad UTF-8", [](CaptureRequest& r) { r.notes = "caf\xe9"; },
       "notes is not valid UTF-8 (byte 3)"},
      {"notes overlong UTF-8", [](CaptureRequest& r) { r.notes = "\xc0\xaf"; }, "notes is not valid UTF-8"},
      {"references_from ../", [](CaptureRequest& r) { r.references_from = "../../etc"; },
       "references_from: '../../etc' is not a capture id"},
      {"references_from absolute", [](CaptureRequest& r) { r.references_from = "/var/lib/mvhsi/captures/x"; },
       "references_from: '/var/lib/mvhsi/captures/x' is not a capture id"},
      {"references_from trailing /",
       [](CaptureRequest& r) { r.references_from = "20260101T000000Z-abcdef/"; },
       "references_from: '20260101T000000Z-abcdef/' is not a capture id"},
  };
  for (const auto& c : cases) {
    CaptureRequest r = request();
    c.set(r);
    const Status st = startError(r);
    EXPECT_EQ(st.code(), absl::StatusCode::kInvalidArgument) << c.name;
    EXPECT_THAT(messageOf(st), HasSubstr(c.message)) << c.name;
  }
  EXPECT_EQ(capturesOnDisk(), 0);
  EXPECT_EQ(controller_->status().state, "idle");
  // At the limits, everything goes through, and the manifest and the catalogue hold the same text.
  CaptureRequest r = request({540});
  r.subject_id = std::string(64, 's');
  r.notes = "Ferse links\n\tgrößer: ✓ ";
  r.notes += std::string(kNotesLimit.max_bytes - r.notes.size(), 'n');
  const std::string id = capture(r);
  auto m = store_->readManifest(id);
  ASSERT_TRUE(m.ok());
  EXPECT_EQ(m->notes, r.notes);
  auto row = catalogue_->get(id);
  ASSERT_TRUE(row.ok() && row->has_value());
  EXPECT_EQ((*row)->notes, r.notes);
  EXPECT_EQ((*row)->subject_id, r.subject_id);
}

TEST_F(CaptureControllerTest, ReferencesMustNameACompleteReferenceCapture) {
  CaptureRequest subject = request({540});
  const std::string subject_id = capture(subject);
  CaptureRequest r = request({540});
  r.references_from = subject_id;
  Status st = startError(r);
  EXPECT_EQ(st.code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_THAT(messageOf(st), HasSubstr("is a subject capture, not a reference capture"));
  r.references_from = "20990101T000000Z-000000";
  EXPECT_EQ(startError(r).code(), absl::StatusCode::kNotFound);

  CaptureRequest ref = request({540});
  ref.kind = CaptureKind::Reference;
  r.references_from = capture(ref);
  EventLog log;
  EXPECT_FALSE(capture(r, log).empty());
  EXPECT_EQ(log.events().back().state, "complete");
}

TEST_F(CaptureControllerTest, BandsCloserThanTheSpectralResolutionAreRefused) {
  Status st = startError(request({540, 540.0001}));
  EXPECT_EQ(st.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(messageOf(st),
              HasSubstr("wavelengths 540 and 540.0001 nm are closer than the LCTF's resolution of 7 nm"));
  EXPECT_THAT(messageOf(startError(request({560, 520, 566}))), HasSubstr("560 and 566 nm"));  // order-free
  EXPECT_THAT(messageOf(startError(request({540, 540}))), HasSubstr("540 nm is listed twice"));
  // The OL490 resolves 2 nm.
  CaptureRequest ol = request({540, 541.5});
  ol.mode = SpectralMode::Ol490;
  EXPECT_THAT(messageOf(startError(ol)), HasSubstr("closer than the OL490's resolution of 2 nm"));
  ol.wavelengths_nm = {540, 542};
  EXPECT_FALSE(capture(ol).empty());
}

TEST_F(CaptureControllerTest, AbortChecksItsFields) {
  auto st = controller_->abort("../x", "");
  EXPECT_EQ(st.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(messageOf(st.status()), HasSubstr("id: '../x' is not a capture id"));
  st = controller_->abort("", std::string(65536, 'r'));
  EXPECT_EQ(st.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(messageOf(st.status()), HasSubstr("reason is 65536 bytes long; at most 256"));
  st = controller_->abort("", "stop\r\nnow");
  EXPECT_THAT(messageOf(st.status()), HasSubstr("reason contains the control character 0x0d"));
  st = controller_->abort("", "patient moved");
  EXPECT_EQ(st.status().code(), absl::StatusCode::kFailedPrecondition);  // valid, but nothing runs
}

// A capture being planned holds the rig: neither a scene load nor an ordinary property write may slip in
// between the planning and the first step. The test holds the cameras (as a preview frame would), so the
// start() stays in planning as long as the test wants.
TEST_F(CaptureControllerTest, SceneLoadsAndPropertyWritesWaitForNoCapture) {
  auto* world = devices_->rig().world();
  ASSERT_NE(world, nullptr);
  const std::string scene = world->renderer().sceneName();
  devices_->acquisition().acquire();
  EventLog log;
  std::promise<StatusOr<std::string>> started;
  std::thread starter([&] {
    uint64_t token = 0;
    started.set_value(controller_->start(request({540}), true, log.callback(), &token));
  });
  Status load;
  for (int i = 0; i < 20000 && (load = controller_->loadScene(scene, {})).ok(); ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  EXPECT_EQ(load.code(), absl::StatusCode::kFailedPrecondition) << "the capture never took the rig";
  EXPECT_THAT(messageOf(load), HasSubstr("a capture is running"));
  auto settle = controller_->setProperty("lctf", "settle_ms", drivers::PropertyValue(30.0), "");
  EXPECT_EQ(settle.status().code(), absl::StatusCode::kFailedPrecondition);
  // Fault injection is settable while busy.
  EXPECT_TRUE(controller_->setProperty("ccd", "sim_fault", std::nullopt, "none").ok());
  devices_->acquisition().release();
  starter.join();
  auto id = started.get_future().get();
  ASSERT_TRUE(id.ok()) << id.status();
  ASSERT_TRUE(log.waitFor(Type::CaptureFinished));
  EXPECT_EQ(log.events().back().state, "complete");
  EXPECT_TRUE(controller_->loadScene(scene, {}).ok());
  EXPECT_TRUE(controller_->setProperty("lctf", "settle_ms", drivers::PropertyValue(30.0), "").ok());
}

TEST_F(CaptureControllerTest, WatchingAFinishedCaptureEndsAsItEnded) {
  const std::string aborted = abortedCapture(request({520, 540, 560}));
  const std::string complete = capture(request({540}));
  makeController();  // restarted: no history
  uint64_t token = 0;
  auto events = controller_->watch(aborted, false, {}, &token);
  ASSERT_TRUE(events.ok()) << events.status();
  ASSERT_EQ(events->size(), 1u);
  EXPECT_EQ(events->front().type, Type::CaptureFinished);
  EXPECT_EQ(events->front().state, "aborted");
  EXPECT_EQ(events->front().code, absl::StatusCode::kAborted);
  EXPECT_THAT(events->front().error, HasSubstr("aborted by the operator: test"));
  events = controller_->watch(complete, false, {}, &token);
  ASSERT_TRUE(events.ok());
  EXPECT_EQ(events->front().code, absl::StatusCode::kOk);
  EXPECT_EQ(controller_->watch("../../x", false, {}, &token).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(controller_->watch("20990101T000000Z-000000", false, {}, &token).status().code(),
            absl::StatusCode::kNotFound);
}

// GetStatus names the capture as soon as start() returns; a client that watches it at once must get its
// stream, not NOT_FOUND, although neither its first event nor its manifest may exist yet.
TEST_F(CaptureControllerTest, TheRunningCaptureIsWatchableAsSoonAsTheStatusNamesIt) {
  for (int i = 0; i < 5; ++i) {
    uint64_t token = 0;
    auto id = controller_->start(request({540}), true, {}, &token);
    ASSERT_TRUE(id.ok()) << id.status();
    EXPECT_EQ(controller_->status().capture_id, *id);
    EventLog watcher;
    uint64_t watch_token = 0;
    auto final_events = controller_->watch(*id, false, watcher.callback(), &watch_token);
    ASSERT_TRUE(final_events.ok()) << final_events.status();
    EXPECT_TRUE(final_events->empty()) << "a running capture is followed live";
    ASSERT_TRUE(watcher.waitFor(Type::CaptureFinished));
    controller_->events().unsubscribe(watch_token);
    EXPECT_EQ(watcher.events().back().state, "complete");
    EXPECT_EQ(watcher.count(Type::CaptureFinished), 1);
  }
}

class ProcessingControllerTest : public CaptureControllerTest {
 protected:
  void SetUp() override { SetUpDaemon("ok"); }
};

TEST_F(ProcessingControllerTest, ReprocessingReportsTheNewRunNotTheOldOne) {
  EventLog first;
  const std::string id = capture(request({540}), first, /*skip_processing=*/false);
  ASSERT_EQ(first.count(Type::ProcessingFinished), 1);

  EventLog rerun;
  uint64_t token = 0;
  ASSERT_TRUE(controller_->process(id, rerun.callback(), &token).ok());
  ASSERT_TRUE(rerun.waitFor(Type::ProcessingFinished));
  controller_->events().unsubscribe(token);
  const auto events = rerun.events();
  EXPECT_EQ(events.front().type, Type::ProcessingStarted);  // nothing of the first run replayed
  EXPECT_EQ(rerun.count(Type::ProcessingFinished), 1);
  EXPECT_EQ(rerun.count(Type::CaptureFinished), 0);
  EXPECT_EQ(events.back().state, "complete");

  // A watcher that comes later sees the capture and the latest run, once.
  EventLog watcher;
  auto replayed = controller_->watch(id, true, watcher.callback(), &token);
  ASSERT_TRUE(replayed.ok() && replayed->empty());
  controller_->events().unsubscribe(token);
  EXPECT_EQ(watcher.count(Type::CaptureFinished), 1);
  EXPECT_EQ(watcher.count(Type::ProcessingStarted), 1);
  EXPECT_EQ(watcher.count(Type::ProcessingFinished), 1);
}

TEST_F(ProcessingControllerTest, ReprocessingACaptureOfAnEarlierDaemonHasAnEnd) {
  const std::string id = capture(request({540}), false);
  makeController();  // restarted: the capture has no history
  EventLog rerun;
  uint64_t token = 0;
  ASSERT_TRUE(controller_->process(id, rerun.callback(), &token).ok());
  ASSERT_TRUE(rerun.waitFor(Type::ProcessingFinished));
  controller_->events().unsubscribe(token);
  // A watcher without processing ends at CAPTURE_FINISHED, which the history now has.
  EventLog watcher;
  auto replayed = controller_->watch(id, false, watcher.callback(), &token);
  ASSERT_TRUE(replayed.ok() && replayed->empty());
  controller_->events().unsubscribe(token);
  ASSERT_EQ(watcher.count(Type::CaptureFinished), 1);
  EXPECT_EQ(watcher.events().front().type, Type::CaptureFinished);
  EXPECT_TRUE(watcher.events().front().processing_follows);
  // Restarted again: the outcome comes from the catalogue.
  makeController();
  auto final_events = controller_->watch(id, true, {}, &token);
  ASSERT_TRUE(final_events.ok());
  ASSERT_EQ(final_events->size(), 2u);
  EXPECT_EQ(final_events->back().type, Type::ProcessingFinished);
  EXPECT_EQ(final_events->back().state, "complete");
}

class FailingProcessingControllerTest : public CaptureControllerTest {
 protected:
  void SetUp() override { SetUpDaemon("fail"); }
};

TEST_F(FailingProcessingControllerTest, WatchingWithProcessingEndsWithTheProcessingFailure) {
  const std::string id = capture(request({540}), false);
  makeController();
  uint64_t token = 0;
  auto events = controller_->watch(id, true, {}, &token);
  ASSERT_TRUE(events.ok());
  ASSERT_EQ(events->size(), 2u);
  EXPECT_EQ(events->back().state, "failed");
  EXPECT_EQ(events->back().code, absl::StatusCode::kInternal);
  EXPECT_THAT(events->back().error, HasSubstr("calibration file missing"));
  events = controller_->watch(id, false, {}, &token);  // the capture itself was fine
  ASSERT_TRUE(events.ok());
  EXPECT_EQ(events->back().code, absl::StatusCode::kOk);
}

TEST_F(CaptureControllerTest, ListCapturesSurvivesARowOfAnOlderVersion) {
  const std::string id = capture(request({540}));
  auto row = catalogue_->get(id);
  ASSERT_TRUE(row.ok() && row->has_value());
  CatalogueEntry legacy = **row;
  legacy.notes = std::string(4 << 20, 'n') + "\xff";
  legacy.subject_id = "P\x01\x02\xc3";
  legacy.error = std::string(64 << 10, 'e');
  ASSERT_TRUE(catalogue_->upsert(legacy).ok());
  CaptureQuery query(*store_, *catalogue_);
  auto rows = query.list({});
  ASSERT_TRUE(rows.ok()) << rows.status();
  ASSERT_EQ(rows->size(), 1u);
  const CatalogueEntry& e = rows->front();
  EXPECT_LE(e.notes.size(), kNotesLimit.max_bytes);
  EXPECT_TRUE(e.notes.ends_with("…"));
  EXPECT_EQ(e.subject_id, "P\uFFFD\uFFFD\uFFFD");
  EXPECT_LE(e.error.size(), 1024u);
  EXPECT_TRUE(checkText("notes", e.notes, kNotesLimit).ok());
}

}  // namespace
}  // namespace mvhsi::daemon
