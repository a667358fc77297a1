// SPDX-License-Identifier: Apache-2.0
// The access rules at work: an in-process mvhsid with bearer tokens on loopback, every RPC of the role table
// called with no token, an unknown token and each role; refusals leave devices, captures and files as they
// were and are written to the audit log. Then the stream limits under a flood of WatchStatus streams.
#include <gmock/gmock.h>
#include <grpcpp/generic/generic_stub.h>
#include <gtest/gtest.h>

#include <future>

#include "core/base/atomic_file.h"
#include "core/base/hash_chain.h"
#include "daemon/auth/rpc_roles.h"
#include "daemon/auth/token_store.h"
#include "daemon/protocol/controller_run_rig.h"
#include "daemon/server/daemon_server.h"
#include "mvhsi/v1/captures.grpc.pb.h"
#include "mvhsi/v1/daemon.grpc.pb.h"
#include "mvhsi/v1/devices.grpc.pb.h"
#include "mvhsi/v1/protocols.grpc.pb.h"
#include "mvhsi/v1/scenes.grpc.pb.h"
#include "tests/daemon/daemon_fixture.h"

namespace mvhsi::daemon {
namespace {

using ::testing::HasSubstr;
namespace pb = ::mvhsi::v1;
namespace fs = std::filesystem;

class AuthServerTest : public testing::DaemonFixture {
 protected:
  void SetUp() override {
    DaemonFixture::SetUp();
    tokens_file_ = dir_ / "tokens";
    for (Role r : {Role::Viewer, Role::Operator, Role::Admin}) {
      auto t = addToken(tokens_file_, std::string(toString(r)) + "-1", r, "2026-12-24T00:00:00Z");
      ASSERT_TRUE(t.ok()) << t.status();
      token_[r] = *t;
    }
  }
  void TearDown() override {
    server_.reset();
    runner_.reset();
    run_rig_.reset();
    runs_.reset();
    preview_.reset();
    DaemonFixture::TearDown();
  }
  void startServer(int max_streams = 256, int per_client = 64) {
    ServerConfig sc;
    sc.tokens = tokens_file_;
    sc.audit_log = dir_ / "audit.log";
    sc.max_streams = max_streams;
    sc.max_streams_per_client = per_client;
    preview_ = std::make_unique<PreviewHub>(*devices_, config_.preview, clock_, log_);
    runs_ = std::make_unique<protocol::RunStore>(store_->root());
    ASSERT_TRUE(runs_->init().ok());
    run_rig_ =
        std::make_unique<protocol::ControllerRunRig>(*controller_, *devices_, *store_, config_.sequencer, "");
    runner_ = std::make_unique<protocol::ProtocolRunner>(*run_rig_, *runs_, clock_, protocol::RunnerOptions{},
                                                         log_);
    server_ = std::make_unique<DaemonServer>(
        ServerParts{*devices_, *store_, *catalogue_, *controller_, *preview_, clock_, *runner_},
        ServerInfo{"127.0.0.1:0", "unit-rig.yaml", config_.preview, sc}, log_);
    const Status st = server_->start();
    ASSERT_TRUE(st.ok()) << st;
    channel_ = grpc::CreateChannel("127.0.0.1:" + std::to_string(server_->port()),
                                   grpc::InsecureChannelCredentials());
  }
  // `token`: "" sends none.
  static std::unique_ptr<grpc::ClientContext> context(const std::string& token, double deadline_s = 20) {
    auto ctx = std::make_unique<grpc::ClientContext>();
    ctx->set_deadline(std::chrono::system_clock::now() +
                      std::chrono::milliseconds(static_cast<int64_t>(deadline_s * 1000)));
    if (!token.empty()) ctx->AddMetadata("authorization", "Bearer " + token);
    return ctx;
  }
  // Any method by name with a serialized request. A stream that goes on (WatchStatus) ends at the deadline.
  grpc::Status call(const std::string& method, const google::protobuf::Message& request,
                    const std::string& token, double deadline_s = 20) {
    grpc::GenericStub stub(channel_);
    auto ctx = context(token, deadline_s);
    std::string bytes = request.SerializeAsString();
    grpc::Slice slice(bytes);
    grpc::ByteBuffer req(&slice, 1), resp;
    std::promise<grpc::Status> done;
    stub.UnaryCall(ctx.get(), method, grpc::StubOptions(), &req, &resp,
                   [&](grpc::Status st) { done.set_value(std::move(st)); });
    return done.get_future().get();
  }
  // A request for `method` that would change something if it got through (an empty one for the others).
  std::unique_ptr<google::protobuf::Message> requestFor(const std::string& method) const {
    if (method.ends_with("/StartCapture")) {
      auto r = std::make_unique<pb::StartCaptureRequest>();
      r->add_wavelengths_nm(540);
      r->set_skip_processing(true);
      return r;
    }
    if (method.ends_with("/SetProperty")) {
      auto r = std::make_unique<pb::SetPropertyRequest>();
      r->set_role("lctf");
      r->set_name("settle_ms");
      r->set_text("77");
      return r;
    }
    if (method.ends_with("/DeleteCapture")) {
      auto r = std::make_unique<pb::DeleteCaptureRequest>();
      r->set_id(existing_);
      return r;
    }
    if (method.ends_with("/LoadScene")) {
      auto r = std::make_unique<pb::LoadSceneRequest>();
      r->set_scene("flat_white");
      return r;
    }
    return std::make_unique<pb::GetStatusRequest>();
  }
  std::string lctfSettle() {
    pb::GetDeviceRequest r;
    r.set_role("lctf");
    pb::Device d;
    auto ctx = context(token_[Role::Viewer]);
    EXPECT_TRUE(pb::Devices::NewStub(channel_)->GetDevice(ctx.get(), r, &d).ok());
    for (const auto& p : d.properties())
      if (p.name() == "settle_ms") return p.value().DebugString();
    return "?";
  }
  size_t captureDirs() const {
    size_t n = 0;
    for ([[maybe_unused]] const auto& e : fs::directory_iterator(dir_ / "data" / "captures")) ++n;
    return n;
  }
  std::vector<std::string> auditRecords() {
    auto report = verifyChainFile(dir_ / "audit.log");
    EXPECT_TRUE(report.ok());
    EXPECT_TRUE(report->intact());
    return report->records;
  }

  fs::path tokens_file_;
  std::map<Role, std::string> token_;
  std::string existing_;
  std::unique_ptr<PreviewHub> preview_;
  std::unique_ptr<protocol::RunStore> runs_;
  std::unique_ptr<protocol::ControllerRunRig> run_rig_;
  std::unique_ptr<protocol::ProtocolRunner> runner_;
  std::unique_ptr<DaemonServer> server_;
  std::shared_ptr<grpc::Channel> channel_;
};

TEST_F(AuthServerTest, EveryRpcRefusesTooLowARoleAndTouchesNothing) {
  existing_ = capture(request({540}));
  ASSERT_FALSE(existing_.empty());
  startServer();
  const std::string settle = lctfSettle();
  const size_t dirs = captureDirs();
  int refusals = 0;
  for (const RpcRule& rule : rpcRules()) {
    const std::string method(rule.method);
    SCOPED_TRACE(method);
    if (!rule.role) {
      // Health stays open: an empty request is a HealthCheckRequest for the whole server.
      if (method.ends_with("/Check")) {
        EXPECT_TRUE(call(method, pb::GetStatusRequest(), "").ok());
      }
      continue;
    }
    const auto request = requestFor(method);
    const auto& req = *request;
    grpc::Status st = call(method, req, "");
    EXPECT_EQ(st.error_code(), grpc::StatusCode::UNAUTHENTICATED);
    EXPECT_THAT(st.error_message(), HasSubstr("authorization: Bearer <token>"));
    st = call(method, req, "mvhsi_not-a-token-of-this-daemon");
    EXPECT_EQ(st.error_code(), grpc::StatusCode::UNAUTHENTICATED);
    EXPECT_THAT(st.error_message(), HasSubstr("not known to this mvhsid"));
    refusals += 2;
    for (Role held : {Role::Viewer, Role::Operator}) {
      if (grants(held, *rule.role)) continue;
      st = call(method, req, token_[held]);
      EXPECT_EQ(st.error_code(), grpc::StatusCode::PERMISSION_DENIED) << toString(held);
      EXPECT_THAT(st.error_message(), HasSubstr("needs " + std::string(toString(*rule.role))));
      ++refusals;
    }
  }
  EXPECT_EQ(lctfSettle(), settle);
  EXPECT_EQ(captureDirs(), dirs);
  EXPECT_TRUE(fs::exists(dir_ / "data" / "captures" / existing_));
  EXPECT_EQ(controller_->status().state, "idle");

  // Every refusal is in the audit log, with who it was.
  const auto records = auditRecords();
  int refused = 0;
  for (const auto& r : records) refused += r.find(R"("phase":"refused")") != std::string::npos;
  EXPECT_EQ(refused, refusals);
  EXPECT_TRUE(std::any_of(records.begin(), records.end(), [](const std::string& r) {
    return r.find(R"("principal":"viewer-1")") != std::string::npos &&
           r.find(R"("rpc":"Captures/DeleteCapture")") != std::string::npos &&
           r.find("PERMISSION_DENIED") != std::string::npos;
  }));
}

TEST_F(AuthServerTest, EachRoleReachesTheHandlersItMay) {
  existing_ = capture(request({540}));
  startServer();
  for (const RpcRule& rule : rpcRules()) {
    if (!rule.role) continue;
    const std::string method(rule.method);
    SCOPED_TRACE(method);
    for (Role held : {Role::Viewer, Role::Operator, Role::Admin}) {
      if (!grants(held, *rule.role) || rule.audited) continue;  // the mutating ones are tried below
      // Reaching the handler is what counts: its answer to an empty request, or the deadline, is fine.
      const grpc::Status st = call(method, *requestFor(method), token_[held], 1.0);
      EXPECT_NE(st.error_code(), grpc::StatusCode::UNAUTHENTICATED) << st.error_message();
      EXPECT_NE(st.error_code(), grpc::StatusCode::PERMISSION_DENIED) << st.error_message();
    }
  }
  // The mutating calls, by the lowest role that may: they do what they say, and the audit log says who.
  pb::SetPropertyRequest set;
  set.set_role("lctf");
  set.set_name("settle_ms");
  set.set_text("77");
  pb::SetPropertyResponse set_resp;
  auto ctx = context(token_[Role::Admin]);
  const grpc::Status st = pb::Devices::NewStub(channel_)->SetProperty(ctx.get(), set, &set_resp);
  ASSERT_TRUE(st.ok()) << st.error_message();
  EXPECT_THAT(lctfSettle(), HasSubstr("77"));

  pb::StartCaptureRequest start;
  start.add_wavelengths_nm(560);
  start.set_skip_processing(true);
  start.set_subject_id("S-0042");
  ctx = context(token_[Role::Operator]);
  auto reader = pb::Captures::NewStub(channel_)->StartCapture(ctx.get(), start);
  pb::CaptureEvent e;
  while (reader->Read(&e)) {
  }
  EXPECT_TRUE(reader->Finish().ok());

  // Cancelling processing is an operator's mutating call: audited with its key fields, whatever it answers.
  pb::CancelProcessingRequest cancel;
  cancel.set_id(existing_);
  cancel.set_reason("test of the audit");
  pb::CancelProcessingResponse cancel_resp;
  ctx = context(token_[Role::Operator]);
  EXPECT_EQ(pb::Captures::NewStub(channel_)->CancelProcessing(ctx.get(), cancel, &cancel_resp).error_code(),
            grpc::StatusCode::FAILED_PRECONDITION);  // it was never processed

  pb::DeleteCaptureRequest del;
  del.set_id(existing_);
  pb::DeleteCaptureResponse del_resp;
  ctx = context(token_[Role::Admin]);
  EXPECT_TRUE(pb::Captures::NewStub(channel_)->DeleteCapture(ctx.get(), del, &del_resp).ok());
  EXPECT_FALSE(fs::exists(dir_ / "data" / "captures" / existing_));

  const auto records = auditRecords();
  const auto has = [&](std::vector<std::string> parts) {
    return std::any_of(records.begin(), records.end(), [&](const std::string& r) {
      return std::all_of(parts.begin(), parts.end(),
                         [&](const std::string& p) { return r.find(p) != std::string::npos; });
    });
  };
  EXPECT_TRUE(has({R"("principal":"admin-1")", R"("rpc":"Devices/SetProperty")", R"("name":"settle_ms")",
                   R"("outcome":"OK")", R"("peer":"ipv4:127.0.0.1:)"}));
  EXPECT_TRUE(has({R"("principal":"operator-1")", R"("rpc":"Captures/StartCapture")", R"("phase":"received")",
                   R"("subject_id":"S-0042")"}));
  EXPECT_TRUE(has({R"("principal":"operator-1")", R"("rpc":"Captures/StartCapture")", R"("phase":"finished")",
                   R"("outcome":"OK")"}));
  EXPECT_TRUE(has({R"("principal":"admin-1")", R"("rpc":"Captures/DeleteCapture")", existing_}));
  EXPECT_TRUE(has({R"("principal":"operator-1")", R"("rpc":"Captures/CancelProcessing")", existing_,
                   "test of the audit", "FAILED_PRECONDITION"}));

  // Reads are not audited.
  EXPECT_FALSE(has({R"("rpc":"Daemon/GetStatus")"}));
}

TEST_F(AuthServerTest, RevokedTokenIsRefusedAtOnce) {
  startServer();
  pb::GetStatusRequest req;
  EXPECT_TRUE(call("/mvhsi.v1.Daemon/GetStatus", req, token_[Role::Viewer]).ok());
  ASSERT_TRUE(revokeToken(tokens_file_, "viewer-1").ok());
  EXPECT_EQ(call("/mvhsi.v1.Daemon/GetStatus", req, token_[Role::Viewer]).error_code(),
            grpc::StatusCode::UNAUTHENTICATED);
  EXPECT_TRUE(call("/mvhsi.v1.Daemon/GetStatus", req, token_[Role::Operator]).ok());
}

// Streams past the per-client and the total limit are refused; the status broadcaster (which feeds the
// systemd watchdog) keeps its 100 ms beat and unary calls keep answering while the streams are open.
TEST_F(AuthServerTest, WatchStatusFloodIsBoundedAndDoesNotStallTheBroadcaster) {
  constexpr int kPerClient = 8, kTotal = 12;
  startServer(kTotal, kPerClient);
  struct Open {
    std::unique_ptr<grpc::ClientContext> ctx;
    std::unique_ptr<grpc::ClientReader<pb::DaemonStatus>> reader;
  };
  auto stub = pb::Daemon::NewStub(channel_);
  const auto open = [&](Role who) {
    Open o{context(token_[who]), nullptr};
    pb::WatchStatusRequest req;
    req.set_interval_s(0.1);
    o.reader = stub->WatchStatus(o.ctx.get(), req);
    return o;
  };
  std::vector<Open> streams;
  pb::DaemonStatus s;
  for (int i = 0; i < kPerClient; ++i) {
    streams.push_back(open(Role::Viewer));
    ASSERT_TRUE(streams.back().reader->Read(&s)) << i;
  }
  Open refused = open(Role::Viewer);
  EXPECT_FALSE(refused.reader->Read(&s));
  grpc::Status st = refused.reader->Finish();
  EXPECT_EQ(st.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED);
  EXPECT_THAT(st.error_message(), HasSubstr("'viewer-1' already has 8 open streams"));
  for (int i = 0; i < kTotal - kPerClient; ++i) {
    streams.push_back(open(Role::Operator));
    ASSERT_TRUE(streams.back().reader->Read(&s)) << i;
  }
  Open over = open(Role::Admin);
  EXPECT_FALSE(over.reader->Read(&s));
  st = over.reader->Finish();
  EXPECT_EQ(st.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED);
  EXPECT_THAT(st.error_message(), HasSubstr("already serves 12 streams"));

  // The open streams are not read: their clients are slow. The broadcaster must not wait for them.
  double worst_beat = 0, worst_call = 0;
  for (int i = 0; i < 20; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    worst_beat = std::max(worst_beat, server_->heartbeatAgeS());
    const auto t0 = std::chrono::steady_clock::now();
    pb::DaemonStatus status;
    auto ctx = context(token_[Role::Admin]);
    ASSERT_TRUE(stub->GetStatus(ctx.get(), pb::GetStatusRequest(), &status).ok());
    worst_call =
        std::max(worst_call, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  }
  EXPECT_LT(worst_beat, 1.0);
  EXPECT_LT(worst_call, 2.0);
  std::cout << "broadcaster beat age at most " << worst_beat << " s, GetStatus at most " << worst_call
            << " s with " << streams.size() << " streams open\n";

  // Closing a stream frees its slot.
  streams.front().ctx->TryCancel();
  (void)streams.front().reader->Finish();
  streams.erase(streams.begin());
  bool reopened = false;
  for (int attempt = 0; attempt < 50 && !reopened; ++attempt) {
    Open again = open(Role::Admin);
    reopened = again.reader->Read(&s);
    again.ctx->TryCancel();
    (void)again.reader->Finish();
    if (!reopened) std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  EXPECT_TRUE(reopened);

  const auto records = auditRecords();
  EXPECT_TRUE(std::any_of(records.begin(), records.end(), [](const std::string& r) {
    return r.find(R"("rpc":"Daemon/WatchStatus")") != std::string::npos &&
           r.find("RESOURCE_EXHAUSTED") != std::string::npos;
  }));
  for (auto& o : streams) o.ctx->TryCancel();
  for (auto& o : streams) (void)o.reader->Finish();
}

// Every streaming call counts against the same limits: device-event watchers fill a client's share, and that
// client's run watch and run download are refused until one of its streams closes.
TEST_F(AuthServerTest, DeviceAndRunStreamsCountAgainstTheStreamLimits) {
  constexpr int kPerClient = 2;
  startServer(16, kPerClient);
  auto devices = pb::Devices::NewStub(channel_);
  auto protocols = pb::Protocols::NewStub(channel_);
  struct Watch {
    std::unique_ptr<grpc::ClientContext> ctx;
    std::unique_ptr<grpc::ClientReader<pb::DeviceEvent>> reader;
  };
  std::vector<Watch> watches;
  for (int i = 0; i < kPerClient; ++i) {
    Watch w{context(token_[Role::Viewer]), nullptr};
    w.reader = devices->WatchDevices(w.ctx.get(), pb::WatchDevicesRequest());
    watches.push_back(std::move(w));
  }
  // What a viewer's WatchRun ends with (no run is active: FAILED_PRECONDITION once it is admitted).
  const auto watchRun = [&] {
    auto ctx = context(token_[Role::Viewer], 5);
    auto reader = protocols->WatchRun(ctx.get(), pb::WatchRunRequest());
    pb::RunDocument doc;
    while (reader->Read(&doc)) {
    }
    return reader->Finish();
  };
  // The watchers are admitted asynchronously: wait until they hold the client's share before probing (a probe
  // sent earlier takes a slot itself and can crowd out a watcher that is still being admitted).
  const auto admitted = [&] {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
    while (server_->streamsOpenBy("'viewer-1'") < kPerClient && std::chrono::steady_clock::now() < deadline)
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    return server_->streamsOpenBy("'viewer-1'");
  };
  ASSERT_EQ(admitted(), kPerClient);
  // Bounded by time, not attempts: on a loaded machine the server may take a while to run the handlers.
  const auto until = [&](grpc::StatusCode code) {
    grpc::Status st;
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
    do {
      st = watchRun();
      if (st.error_code() == code) break;
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    } while (std::chrono::steady_clock::now() < deadline);
    return st;
  };
  grpc::Status st = until(grpc::StatusCode::RESOURCE_EXHAUSTED);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED) << st.error_message();
  EXPECT_THAT(st.error_message(), HasSubstr("'viewer-1' already has 2 open streams"));

  pb::DownloadRunFileRequest download;
  download.set_run_id("20261224T120000Z-000000");
  download.set_path("report.html");
  auto dctx = context(token_[Role::Viewer], 5);
  auto dreader = protocols->DownloadRunFile(dctx.get(), download);
  pb::FileChunk chunk;
  EXPECT_FALSE(dreader->Read(&chunk));
  EXPECT_EQ(dreader->Finish().error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED);

  // Another client is not affected.
  auto octx = context(token_[Role::Operator], 5);
  auto oreader = protocols->WatchRun(octx.get(), pb::WatchRunRequest());
  pb::RunDocument doc;
  EXPECT_FALSE(oreader->Read(&doc));
  EXPECT_EQ(oreader->Finish().error_code(), grpc::StatusCode::FAILED_PRECONDITION);

  // A closed watcher frees its slot.
  watches.front().ctx->TryCancel();
  (void)watches.front().reader->Finish();
  st = until(grpc::StatusCode::FAILED_PRECONDITION);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::FAILED_PRECONDITION) << st.error_message();
  for (auto& w : watches) w.ctx->TryCancel();
  for (size_t i = 1; i < watches.size(); ++i) (void)watches[i].reader->Finish();
}

}  // namespace
}  // namespace mvhsi::daemon
