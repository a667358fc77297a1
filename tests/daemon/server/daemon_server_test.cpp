// SPDX-License-Identifier: Apache-2.0
// The gRPC server in-process, over a loopback channel, on the simulated rig: every request field a client
// controls, tried with a bad value, and the answer it gets; streams that end as the capture really ended.
#include "daemon/server/daemon_server.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <functional>

#include "daemon/protocol/controller_run_rig.h"
#include "daemon/server/conversions.h"
#include "mvhsi/v1/captures.grpc.pb.h"
#include "mvhsi/v1/daemon.grpc.pb.h"
#include "mvhsi/v1/devices.grpc.pb.h"
#include "mvhsi/v1/preview.grpc.pb.h"
#include "mvhsi/v1/scenes.grpc.pb.h"
#include "tests/daemon/daemon_fixture.h"

namespace mvhsi::daemon {
namespace {

using ::testing::HasSubstr;
namespace pb = ::mvhsi::v1;

// Public: the table of bad requests below drives it from outside.
class DaemonServerTest : public testing::DaemonFixture {
 public:
  void SetUp() override {
    DaemonFixture::SetUp();
    startServer();
  }
  void startServer() {
    preview_ = std::make_unique<PreviewHub>(*devices_, config_.preview, clock_, log_);
    runs_ = std::make_unique<protocol::RunStore>(store_->root());
    ASSERT_TRUE(runs_->init().ok());
    run_rig_ =
        std::make_unique<protocol::ControllerRunRig>(*controller_, *devices_, *store_, config_.sequencer, "");
    runner_ = std::make_unique<protocol::ProtocolRunner>(*run_rig_, *runs_, clock_, protocol::RunnerOptions{},
                                                         log_);
    server_ = std::make_unique<DaemonServer>(
        ServerParts{*devices_, *store_, *catalogue_, *controller_, *preview_, clock_, *runner_},
        ServerInfo{"127.0.0.1:0", "unit-rig.yaml", config_.preview, ServerConfig{}}, log_);
    ASSERT_TRUE(server_->start().ok());
    auto channel = grpc::CreateChannel("127.0.0.1:" + std::to_string(server_->port()),
                                       grpc::InsecureChannelCredentials());
    captures_ = pb::Captures::NewStub(channel);
    devices_stub_ = pb::Devices::NewStub(channel);
    daemon_ = pb::Daemon::NewStub(channel);
    preview_stub_ = pb::Preview::NewStub(channel);
    scenes_ = pb::Scenes::NewStub(channel);
  }
  void stopServer() {
    server_.reset();
    runner_.reset();
    run_rig_.reset();
    preview_.reset();
  }
  void TearDown() override {
    stopServer();
    DaemonFixture::TearDown();
  }
  static std::unique_ptr<grpc::ClientContext> context() {
    auto ctx = std::make_unique<grpc::ClientContext>();
    ctx->set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(60));
    return ctx;
  }
  // A server stream read to its end: its messages and how it ended.
  template <typename Message, typename Open>
  std::pair<std::vector<Message>, grpc::Status> readAll(Open&& open) {
    auto ctx = context();
    auto reader = open(ctx.get());
    std::vector<Message> out;
    Message m;
    while (reader->Read(&m)) out.push_back(m);
    return {out, reader->Finish()};
  }
  std::pair<std::vector<pb::CaptureEvent>, grpc::Status> startCapture(const pb::StartCaptureRequest& r) {
    return readAll<pb::CaptureEvent>([&](auto* ctx) { return captures_->StartCapture(ctx, r); });
  }
  static pb::StartCaptureRequest captureRequest() {
    pb::StartCaptureRequest r;
    r.add_wavelengths_nm(540);
    r.set_skip_processing(true);
    return r;
  }

  std::unique_ptr<PreviewHub> preview_;
  std::unique_ptr<protocol::RunStore> runs_;
  std::unique_ptr<protocol::ControllerRunRig> run_rig_;
  std::unique_ptr<protocol::ProtocolRunner> runner_;
  std::unique_ptr<DaemonServer> server_;
  std::unique_ptr<pb::Captures::Stub> captures_;
  std::unique_ptr<pb::Devices::Stub> devices_stub_;
  std::unique_ptr<pb::Daemon::Stub> daemon_;
  std::unique_ptr<pb::Preview::Stub> preview_stub_;
  std::unique_ptr<pb::Scenes::Stub> scenes_;
};

// One bad request: what is sent, the code and the words of the answer.
struct BadRequest {
  std::string what;
  std::function<grpc::Status(DaemonServerTest&)> send;
  grpc::StatusCode code;
  std::string message;
};

std::vector<BadRequest> badRequests(const std::string& subject_capture) {
  using C = grpc::StatusCode;
  auto start = [](std::function<void(pb::StartCaptureRequest&)> edit) {
    return [edit](DaemonServerTest& t) {
      pb::StartCaptureRequest r = DaemonServerTest::captureRequest();
      edit(r);
      auto [events, st] = t.startCapture(r);
      EXPECT_TRUE(events.empty()) << "a refused capture streams nothing";
      return st;
    };
  };
  auto preview = [](std::function<void(pb::PreviewRequest&)> edit) {
    return [edit](DaemonServerTest& t) {
      pb::PreviewRequest r;
      r.set_max_frames(1);
      edit(r);
      return t.readAll<pb::PreviewFrame>([&](auto* ctx) { return t.preview_stub_->StreamPreview(ctx, r); })
          .second;
    };
  };
  auto list = [](std::function<void(pb::ListCapturesRequest&)> edit) {
    return [edit](DaemonServerTest& t) {
      pb::ListCapturesRequest r;
      edit(r);
      pb::ListCapturesResponse resp;
      return t.captures_->ListCaptures(DaemonServerTest::context().get(), r, &resp);
    };
  };
  auto abort = [](std::string id, std::string reason) {
    return [id, reason](DaemonServerTest& t) {
      pb::AbortCaptureRequest r;
      r.set_id(id);
      r.set_reason(reason);
      pb::AbortCaptureResponse resp;
      return t.captures_->AbortCapture(DaemonServerTest::context().get(), r, &resp);
    };
  };
  auto cancel = [](std::string id, std::string reason) {
    return [id, reason](DaemonServerTest& t) {
      pb::CancelProcessingRequest r;
      r.set_id(id);
      r.set_reason(reason);
      pb::CancelProcessingResponse resp;
      return t.captures_->CancelProcessing(DaemonServerTest::context().get(), r, &resp);
    };
  };
  auto get = [](std::string id) {
    return [id](DaemonServerTest& t) {
      pb::GetCaptureRequest r;
      r.set_id(id);
      pb::Capture resp;
      return t.captures_->GetCapture(DaemonServerTest::context().get(), r, &resp);
    };
  };
  auto download = [](std::string id, std::string path) {
    return [id, path](DaemonServerTest& t) {
      pb::DownloadFileRequest r;
      r.set_capture_id(id);
      r.set_path(path);
      return t.readAll<pb::FileChunk>([&](auto* ctx) { return t.captures_->DownloadFile(ctx, r); }).second;
    };
  };
  auto watchStatus = [](double interval) {
    return [interval](DaemonServerTest& t) {
      pb::WatchStatusRequest r;
      r.set_interval_s(interval);
      return t.readAll<pb::DaemonStatus>([&](auto* ctx) { return t.daemon_->WatchStatus(ctx, r); }).second;
    };
  };
  const double nan = std::nan("");
  return {
      {"StartCapture mode 7", start([](auto& r) { r.set_mode(pb::SpectralMode(7)); }), C::INVALID_ARGUMENT,
       "mode: 7 is not a value this daemon knows"},
      {"StartCapture kind 9", start([](auto& r) { r.set_kind(pb::CaptureKind(9)); }), C::INVALID_ARGUMENT,
       "kind: 9 is not a value this daemon knows"},
      {"StartCapture subject_id with NUL", start([](auto& r) {
         r.set_subject_id(
             std::string("P-00\0"
                         "42",
                         7));
       }),
       C::INVALID_ARGUMENT, "subject_id contains the control character 0x00 at byte 4"},
      {"StartCapture subject_id 65 bytes", start([](auto& r) { r.set_subject_id(std::string(65, 'p')); }),
       C::INVALID_ARGUMENT, "subject_id is 65 bytes long; at most 64 bytes are allowed"},
      {"StartCapture session_id with a newline", start([](auto& r) { r.set_session_id("s\n1"); }),
       C::INVALID_ARGUMENT, "session_id contains the control character 0x0a"},
      {"StartCapture notes 1 MiB", start([](auto& r) { r.set_notes(std::string(1 << 20, 'n')); }),
       C::INVALID_ARGUMENT, "notes is 1048576 bytes long; at most 4096 bytes are allowed"},
      // gRPC's protobuf runtime refuses to parse it (grpc++ 1.51 answers UNIMPLEMENTED, without a message):
      // the handler never sees it. The daemon's own UTF-8 check covers what does not come over the wire.
      {"StartCapture notes not UTF-8", start([](auto& r) { r.set_notes("caf\xe9"); }), C::UNIMPLEMENTED, ""},
      {"StartCapture references_from ../", start([](auto& r) { r.set_references_from("../../../etc"); }),
       C::INVALID_ARGUMENT, "references_from: '../../../etc' is not a capture id"},
      {"StartCapture references_from absolute", start([](auto& r) { r.set_references_from("/etc/passwd"); }),
       C::INVALID_ARGUMENT, "references_from: '/etc/passwd' is not a capture id"},
      {"StartCapture references_from id/",
       start([&](auto& r) { r.set_references_from(subject_capture + "/"); }), C::INVALID_ARGUMENT,
       "is not a capture id"},
      {"StartCapture references_from a subject capture",
       start([&](auto& r) { r.set_references_from(subject_capture); }), C::FAILED_PRECONDITION,
       "is a subject capture, not a reference capture"},
      {"StartCapture references_from unknown",
       start([](auto& r) { r.set_references_from("20990101T000000Z-000000"); }), C::NOT_FOUND,
       "reference capture 20990101T000000Z-000000 not found"},
      {"StartCapture 540 and 540.0001 nm", start([](auto& r) {
         r.clear_wavelengths_nm();
         r.add_wavelengths_nm(540);
         r.add_wavelengths_nm(540.0001);
       }),
       C::INVALID_ARGUMENT, "closer than the LCTF's resolution of 7 nm"},
      {"StartCapture NaN nm", start([nan](auto& r) { r.set_wavelengths_nm(0, nan); }), C::OUT_OF_RANGE,
       "outside the LCTF's range"},
      {"StartCapture NaN exposure", start([nan](auto& r) { r.add_exposures_s(nan); }), C::OUT_OF_RANGE,
       "exposure nan s for 540 nm is outside the allowed"},
      {"AbortCapture reason 64 KiB", abort("", std::string(64 << 10, 'r')), C::INVALID_ARGUMENT,
       "reason is 65536 bytes long; at most 256 bytes are allowed"},
      {"AbortCapture reason with CR", abort("", "a\rb"), C::INVALID_ARGUMENT,
       "reason contains the control character 0x0d"},
      {"AbortCapture id ../", abort("../x", ""), C::INVALID_ARGUMENT, "id: '../x' is not a capture id"},
      {"CancelProcessing id ../", cancel("../x", ""), C::INVALID_ARGUMENT, "id: '../x' is not a capture id"},
      {"CancelProcessing reason 64 KiB", cancel(subject_capture, std::string(64 << 10, 'r')),
       C::INVALID_ARGUMENT, "reason is 65536 bytes long; at most 256 bytes are allowed"},
      {"CancelProcessing unknown capture", cancel("20260101T000000Z-abcdef", ""), C::NOT_FOUND,
       "no capture 20260101T000000Z-abcdef"},
      {"CancelProcessing with nothing to cancel", cancel(subject_capture, ""), C::FAILED_PRECONDITION,
       "capture " + subject_capture + " has no processing queued or running (its processing is skipped)"},
      {"GetCapture id ../catalogue.sqlite", get("../catalogue.sqlite"), C::INVALID_ARGUMENT,
       "id: '../catalogue.sqlite' is not a capture id"},
      {"GetCapture id empty", get(""), C::INVALID_ARGUMENT, "id: '' is not a capture id"},
      {"DownloadFile capture_id ..", download("..", "catalogue.sqlite"), C::INVALID_ARGUMENT,
       "capture_id: '..' is not a capture id"},
      {"DownloadFile path ../../catalogue.sqlite", download(subject_capture, "../../catalogue.sqlite"),
       C::NOT_FOUND, "has no file '../../catalogue.sqlite'"},
      {"DownloadFile path /etc/passwd", download(subject_capture, "/etc/passwd"), C::NOT_FOUND,
       "has no file '/etc/passwd'"},
      {"ListCaptures state bogus", list([](auto& r) { r.set_state("complted"); }), C::INVALID_ARGUMENT,
       "state: 'complted' is not a capture state"},
      {"ListCaptures kind bogus", list([](auto& r) { r.set_kind("patient"); }), C::INVALID_ARGUMENT,
       "kind: 'patient' is not a capture kind"},
      {"ListCaptures limit -1", list([](auto& r) { r.set_limit(-1); }), C::INVALID_ARGUMENT,
       "limit: -1 is negative"},
      {"ListCaptures subject_id 100 bytes", list([](auto& r) { r.set_subject_id(std::string(100, 's')); }),
       C::INVALID_ARGUMENT, "subject_id is 100 bytes long"},
      {"StreamPreview source 5", preview([](auto& r) { r.set_source(pb::PreviewSource(5)); }),
       C::INVALID_ARGUMENT, "source: 5 is not a value this daemon knows"},
      {"StreamPreview fps -1", preview([](auto& r) { r.set_fps(-1); }), C::INVALID_ARGUMENT,
       "fps: -1 is not a frame rate"},
      {"StreamPreview fps NaN", preview([nan](auto& r) { r.set_fps(nan); }), C::INVALID_ARGUMENT,
       "fps: nan is not a frame rate"},
      {"StreamPreview max_side -8", preview([](auto& r) { r.set_max_side(-8); }), C::INVALID_ARGUMENT,
       "max_side: -8 is negative"},
      {"StreamPreview max_frames -1", preview([](auto& r) { r.set_max_frames(-1); }), C::INVALID_ARGUMENT,
       "max_frames: -1 is negative"},
      {"StreamPreview format gif", preview([](auto& r) { r.set_format("gif"); }), C::INVALID_ARGUMENT,
       "preview format must be jpeg or png"},
      {"WatchStatus interval -1", watchStatus(-1), C::INVALID_ARGUMENT, "interval_s: -1 is not an interval"},
      {"WatchStatus interval NaN", watchStatus(nan), C::INVALID_ARGUMENT,
       "interval_s: nan is not an interval"},
      {"DeleteCapture id a/b",
       [](DaemonServerTest& t) {
         pb::DeleteCaptureRequest r;
         r.set_id("a/b");
         pb::DeleteCaptureResponse resp;
         return t.captures_->DeleteCapture(DaemonServerTest::context().get(), r, &resp);
       },
       C::INVALID_ARGUMENT, "id: 'a/b' is not a capture id"},
      {"ProcessCapture id ../..",
       [](DaemonServerTest& t) {
         pb::ProcessCaptureRequest r;
         r.set_id("../..");
         return t.readAll<pb::CaptureEvent>([&](auto* ctx) { return t.captures_->ProcessCapture(ctx, r); })
             .second;
       },
       C::INVALID_ARGUMENT, "id: '../..' is not a capture id"},
      {"WatchCapture id with a newline",
       [](DaemonServerTest& t) {
         pb::WatchCaptureRequest r;
         r.set_id("x\ny");
         return t.readAll<pb::CaptureEvent>([&](auto* ctx) { return t.captures_->WatchCapture(ctx, r); })
             .second;
       },
       C::INVALID_ARGUMENT, "id: 'x?y' is not a capture id"},
      {"AcknowledgePrompt capture_id a/b",
       [](DaemonServerTest& t) {
         pb::AcknowledgePromptRequest r;
         r.set_capture_id("a/b");
         pb::AcknowledgePromptResponse resp;
         return t.captures_->AcknowledgePrompt(DaemonServerTest::context().get(), r, &resp);
       },
       C::INVALID_ARGUMENT, "capture_id: 'a/b' is not a capture id"},
      {"AcknowledgePrompt with nothing waiting",
       [](DaemonServerTest& t) {
         pb::AcknowledgePromptResponse resp;
         return t.captures_->AcknowledgePrompt(DaemonServerTest::context().get(), {}, &resp);
       },
       C::NOT_FOUND, "nothing waits for the operator"},
      {"SetProperty without a value",
       [](DaemonServerTest& t) {
         pb::SetPropertyRequest r;
         r.set_role("lctf");
         r.set_name("settle_ms");
         pb::SetPropertyResponse resp;
         return t.devices_stub_->SetProperty(DaemonServerTest::context().get(), r, &resp);
       },
       C::INVALID_ARGUMENT, "SetProperty needs a value or a text"},
      {"SetProperty role 64 KiB",
       [](DaemonServerTest& t) {
         pb::SetPropertyRequest r;
         r.set_role(std::string(64 << 10, 'x'));
         r.set_name("settle_ms");
         r.set_text("1");
         pb::SetPropertyResponse resp;
         return t.devices_stub_->SetProperty(DaemonServerTest::context().get(), r, &resp);
       },
       C::NOT_FOUND, "no device 'xxxx"},
  };
}

TEST_F(DaemonServerTest, EveryBadRequestFieldGetsItsOwnAnswer) {
  auto [events, st] = startCapture(captureRequest());
  ASSERT_TRUE(st.ok()) << st.error_message();
  const std::string subject_capture = events.back().capture_id();
  for (const BadRequest& b : badRequests(subject_capture)) {
    const grpc::Status answer = b.send(*this);
    EXPECT_EQ(answer.error_code(), b.code) << b.what << ": " << answer.error_message();
    EXPECT_THAT(answer.error_message(), HasSubstr(b.message)) << b.what;
    // The answer fits in the trailer, whatever the request quoted.
    EXPECT_LE(answer.error_message().size(), kMaxErrorBytes + 3) << b.what;
  }
  // Nothing but the one good capture was created.
  pb::ListCapturesResponse list;
  ASSERT_TRUE(captures_->ListCaptures(context().get(), {}, &list).ok());
  EXPECT_EQ(list.captures_size(), 1);
  EXPECT_EQ(store_->listCaptures().size(), 1u);
}

// The device manager's supervisors report a lost device on WatchDevices (and reopen it in the background);
// the stream runs until the client cancels.
TEST_F(DaemonServerTest, WatchDevicesStreamsALostCameraUntilCancelled) {
  devices_->start();
  grpc::ClientContext ctx;
  auto reader = devices_stub_->WatchDevices(&ctx, pb::WatchDevicesRequest{});
  drivers::FrameCamera* ccd = devices_->rig().ccd();
  ASSERT_TRUE(ccd->properties().set("sim_fault", std::string("disconnect")).ok());
  EXPECT_EQ(ccd->snap(std::chrono::seconds(5)).status().code(), absl::StatusCode::kUnavailable);
  pb::DeviceEvent e;
  ASSERT_TRUE(reader->Read(&e));
  EXPECT_EQ(e.role(), "ccd");
  EXPECT_EQ(e.connection(), pb::CONNECTION_STATE_LOST);
  EXPECT_EQ(e.state(), pb::DEVICE_STATE_DISCONNECTED);
  EXPECT_THAT(e.message(), HasSubstr("ccd lost: ccd (sim): camera vanished"));
  EXPECT_FALSE(e.time().empty());
  ASSERT_TRUE(reader->Read(&e));  // reopened after the first back-off (1 s)
  EXPECT_EQ(e.connection(), pb::CONNECTION_STATE_CONNECTED);
  ctx.TryCancel();
  while (reader->Read(&e)) {
  }
  EXPECT_EQ(reader->Finish().error_code(), grpc::StatusCode::CANCELLED);
}

TEST_F(DaemonServerTest, WatchingAnAbortedCaptureDoesNotEndOk) {
  CaptureRequest r = request({520, 540, 560});
  const std::string id = abortedCapture(r);
  // From the event history, and after a restart from the manifest.
  for (bool restart : {false, true}) {
    if (restart) {
      stopServer();
      makeController();
      startServer();
    }
    pb::WatchCaptureRequest w;
    w.set_id(id);
    auto [watched, st] = readAll<pb::CaptureEvent>([&](auto* c) { return captures_->WatchCapture(c, w); });
    EXPECT_EQ(st.error_code(), grpc::StatusCode::ABORTED) << "restart " << restart;
    EXPECT_THAT(st.error_message(), HasSubstr("aborted by the operator: test"));
    ASSERT_FALSE(watched.empty());
    EXPECT_EQ(watched.back().type(), pb::CaptureEvent::CAPTURE_FINISHED);
    EXPECT_EQ(watched.back().capture_state_enum(), pb::CAPTURE_STATE_ABORTED);
  }
}

TEST_F(DaemonServerTest, ResponsesCarryTheEnumsBesideTheStrings) {
  auto [events, st] = startCapture(captureRequest());
  ASSERT_TRUE(st.ok());
  EXPECT_EQ(events.back().capture_state_enum(), pb::CAPTURE_STATE_COMPLETE);
  for (const auto& e : events) {
    if (e.type() == pb::CaptureEvent::STEP_FINISHED) {
      EXPECT_NE(e.step_kind_enum(), pb::STEP_KIND_UNSPECIFIED) << e.step_kind();
    }
  }
  pb::GetCaptureRequest g;
  g.set_id(events.back().capture_id());
  pb::Capture c;
  ASSERT_TRUE(captures_->GetCapture(context().get(), g, &c).ok());
  EXPECT_EQ(c.summary().state_enum(), pb::CAPTURE_STATE_COMPLETE);
  EXPECT_EQ(c.summary().kind_enum(), pb::CAPTURE_KIND_SUBJECT);
  EXPECT_EQ(c.summary().mode_enum(), pb::SPECTRAL_MODE_LCTF);
  EXPECT_EQ(c.summary().processing_state_enum(), pb::PROCESSING_STATE_SKIPPED);
  pb::DaemonStatus s;
  ASSERT_TRUE(daemon_->GetStatus(context().get(), {}, &s).ok());
  EXPECT_EQ(s.state_enum(), pb::DAEMON_STATE_IDLE);
  EXPECT_EQ(s.last_capture_state_enum(), pb::CAPTURE_STATE_COMPLETE);
  for (const auto& d : s.devices()) EXPECT_EQ(d.state_enum(), pb::DEVICE_STATE_READY) << d.role();
  pb::Device dev;
  pb::GetDeviceRequest gd;
  gd.set_role("lctf");
  ASSERT_TRUE(devices_stub_->GetDevice(context().get(), gd, &dev).ok());
  EXPECT_EQ(dev.kind_enum(), pb::DEVICE_KIND_TUNABLE_FILTER);
}

class ProcessingServerTest : public DaemonServerTest {
 protected:
  void SetUp() override {
    SetUpDaemon("ok");
    startServer();
  }
};

TEST_F(ProcessingServerTest, ProcessCaptureStreamsTheNewRun) {
  pb::StartCaptureRequest r = captureRequest();
  r.set_skip_processing(false);
  r.set_wait_for_processing(true);
  auto [first, st] = startCapture(r);
  ASSERT_TRUE(st.ok()) << st.error_message();
  ASSERT_EQ(first.back().type(), pb::CaptureEvent::PROCESSING_FINISHED);
  const std::string id = first.back().capture_id();
  // At once, as a script would: the first run is over, the second is not refused nor replayed.
  pb::ProcessCaptureRequest p;
  p.set_id(id);
  auto [rerun, rst] = readAll<pb::CaptureEvent>([&](auto* c) { return captures_->ProcessCapture(c, p); });
  ASSERT_TRUE(rst.ok()) << rst.error_message();
  ASSERT_FALSE(rerun.empty());
  EXPECT_EQ(rerun.front().type(), pb::CaptureEvent::PROCESSING_STARTED);
  EXPECT_EQ(rerun.back().type(), pb::CaptureEvent::PROCESSING_FINISHED);
  EXPECT_EQ(rerun.back().processing_state_enum(), pb::PROCESSING_STATE_COMPLETE);
  int finished = 0;
  for (const auto& e : rerun) finished += e.type() == pb::CaptureEvent::PROCESSING_FINISHED;
  EXPECT_EQ(finished, 1);
}

class CancelProcessingServerTest : public DaemonServerTest {
 protected:
  // fake_processor.sh hang-once: the first processing of a capture hangs until stopped, the next completes.
  void SetUp() override {
    SetUpDaemon("hang-once");
    startServer();
  }
};

// A client cancels a running processing: the RPC answers once it has stopped, the capture's stream ends
// with PROCESSING_FINISHED cancelled and ABORTED, GetCapture and ListCaptures say cancelled, and the
// capture can be processed again.
TEST_F(CancelProcessingServerTest, CancelledProcessingEndsTheStreamAndShowsInTheCapture) {
  pb::StartCaptureRequest r = captureRequest();
  r.set_skip_processing(false);
  r.set_wait_for_processing(true);
  auto ctx = context();
  auto reader = captures_->StartCapture(ctx.get(), r);
  std::vector<pb::CaptureEvent> events;
  pb::CaptureEvent e;
  while (reader->Read(&e)) {
    events.push_back(e);
    if (e.type() == pb::CaptureEvent::PROCESSING_PROGRESS) break;  // it runs (and hangs)
  }
  ASSERT_EQ(events.back().type(), pb::CaptureEvent::PROCESSING_PROGRESS);
  const std::string id = events.back().capture_id();

  pb::CancelProcessingRequest cancel;
  cancel.set_id(id);
  cancel.set_reason("wrong site");
  pb::CancelProcessingResponse resp;
  const grpc::Status st = captures_->CancelProcessing(context().get(), cancel, &resp);
  ASSERT_TRUE(st.ok()) << st.error_message();
  EXPECT_EQ(resp.capture_id(), id);
  EXPECT_EQ(resp.previous_state(), pb::PROCESSING_STATE_RUNNING);
  EXPECT_EQ(resp.state(), pb::PROCESSING_STATE_CANCELLED);
  EXPECT_EQ(resp.error(), "cancelled by the operator: wrong site");

  while (reader->Read(&e)) events.push_back(e);
  EXPECT_EQ(reader->Finish().error_code(), grpc::StatusCode::ABORTED);
  EXPECT_EQ(events.back().type(), pb::CaptureEvent::PROCESSING_FINISHED);
  EXPECT_EQ(events.back().processing_state_enum(), pb::PROCESSING_STATE_CANCELLED);
  EXPECT_EQ(events.back().state(), "cancelled");

  pb::GetCaptureRequest get;
  get.set_id(id);
  pb::Capture c;
  ASSERT_TRUE(captures_->GetCapture(context().get(), get, &c).ok());
  EXPECT_EQ(c.summary().processing_state(), "cancelled");
  EXPECT_EQ(c.summary().processing_state_enum(), pb::PROCESSING_STATE_CANCELLED);
  EXPECT_EQ(c.summary().processing_error(), "cancelled by the operator: wrong site");
  for (const auto& f : c.files()) EXPECT_NE(f.role(), "processed") << f.path();
  pb::ListCapturesResponse list;
  ASSERT_TRUE(captures_->ListCaptures(context().get(), {}, &list).ok());
  ASSERT_EQ(list.captures_size(), 1);
  EXPECT_EQ(list.captures(0).processing_state_enum(), pb::PROCESSING_STATE_CANCELLED);

  pb::ProcessCaptureRequest p;
  p.set_id(id);
  auto [rerun, rst] = readAll<pb::CaptureEvent>([&](auto* x) { return captures_->ProcessCapture(x, p); });
  ASSERT_TRUE(rst.ok()) << rst.error_message();
  EXPECT_EQ(rerun.back().processing_state_enum(), pb::PROCESSING_STATE_COMPLETE);
}

}  // namespace
}  // namespace mvhsi::daemon
