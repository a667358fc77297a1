// SPDX-License-Identifier: Apache-2.0
// The access-control parts without a server: the role table, tokens and their file, the listen-address rules,
// the audit log's chain across restarts, the stream limits.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <spdlog/sinks/null_sink.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/wait.h>

#include <fstream>

#include "core/base/atomic_file.h"
#include "core/base/hash_chain.h"
#include "daemon/auth/audit_log.h"
#include "daemon/auth/auth_processor.h"
#include "daemon/auth/rpc_roles.h"
#include "daemon/auth/server_security.h"
#include "daemon/auth/token_store.h"
#include "daemon/server/stream_limits.h"
#include "tests/daemon/temp_dir.h"

namespace mvhsi::daemon {
namespace {

using ::testing::HasSubstr;
namespace fs = std::filesystem;

// The access rules as the issue and docs/security.md state them, written out once more so that a change to
// the table in daemon/auth/rpc_roles.cpp has to be made here too, on purpose.
struct Expected {
  const char* method;
  const char* role;  // "" = open
  bool audited;
};
constexpr Expected kExpected[] = {
    {"/grpc.health.v1.Health/Check", "", false},
    {"/grpc.health.v1.Health/Watch", "", false},
    {"/grpc.reflection.v1alpha.ServerReflection/ServerReflectionInfo", "viewer", false},
    {"/grpc.reflection.v1.ServerReflection/ServerReflectionInfo", "viewer", false},
    {"/mvhsi.v1.Daemon/GetStatus", "viewer", false},
    {"/mvhsi.v1.Daemon/WatchStatus", "viewer", false},
    {"/mvhsi.v1.Devices/ListDevices", "viewer", false},
    {"/mvhsi.v1.Devices/GetDevice", "viewer", false},
    {"/mvhsi.v1.Devices/SetProperty", "admin", true},
    {"/mvhsi.v1.Devices/WatchDevices", "viewer", false},
    {"/mvhsi.v1.Captures/StartCapture", "operator", true},
    {"/mvhsi.v1.Captures/WatchCapture", "viewer", false},
    {"/mvhsi.v1.Captures/AbortCapture", "operator", true},
    {"/mvhsi.v1.Captures/GetCapture", "viewer", false},
    {"/mvhsi.v1.Captures/ListCaptures", "viewer", false},
    {"/mvhsi.v1.Captures/DeleteCapture", "admin", true},
    {"/mvhsi.v1.Captures/DownloadFile", "viewer", false},
    {"/mvhsi.v1.Captures/ProcessCapture", "operator", true},
    {"/mvhsi.v1.Captures/CancelProcessing", "operator", true},
    {"/mvhsi.v1.Captures/AcknowledgePrompt", "operator", true},
    {"/mvhsi.v1.Preview/StreamPreview", "operator", true},
    {"/mvhsi.v1.Scenes/ListScenes", "viewer", false},
    {"/mvhsi.v1.Scenes/LoadScene", "admin", true},
    {"/mvhsi.v1.Protocols/ListProtocols", "viewer", false},
    {"/mvhsi.v1.Protocols/ValidateProtocol", "viewer", false},
    {"/mvhsi.v1.Protocols/StartRun", "operator", true},
    {"/mvhsi.v1.Protocols/PauseRun", "operator", true},
    {"/mvhsi.v1.Protocols/ResumeRun", "operator", true},
    {"/mvhsi.v1.Protocols/StopRun", "operator", true},
    {"/mvhsi.v1.Protocols/AbortRun", "operator", true},
    {"/mvhsi.v1.Protocols/AckPrompt", "operator", true},
    {"/mvhsi.v1.Protocols/WatchRun", "viewer", false},
    {"/mvhsi.v1.Protocols/GetRun", "viewer", false},
    {"/mvhsi.v1.Protocols/ListRuns", "viewer", false},
    {"/mvhsi.v1.Protocols/DownloadRunFile", "viewer", false},
};

TEST(RoleTable, IsTheOneDocumented) {
  ASSERT_EQ(rpcRules().size(), std::size(kExpected));
  for (const auto& e : kExpected) {
    SCOPED_TRACE(e.method);
    const RpcRule* r = findRpcRule(e.method);
    ASSERT_NE(r, nullptr);
    EXPECT_EQ(r->role ? std::string(toString(*r->role)) : "", e.role);
    EXPECT_EQ(r->audited, e.audited);
  }
  EXPECT_EQ(findRpcRule("/mvhsi.v1.Captures/Nope"), nullptr);
}

TEST(RoleTable, EachRoleIncludesTheOnesBelow) {
  EXPECT_TRUE(grants(Role::Admin, Role::Operator));
  EXPECT_TRUE(grants(Role::Operator, Role::Viewer));
  EXPECT_FALSE(grants(Role::Viewer, Role::Operator));
  EXPECT_FALSE(grants(Role::Operator, Role::Admin));
  EXPECT_EQ(*parseRole("operator"), Role::Operator);
  EXPECT_THAT(messageOf(parseRole("root").status()), HasSubstr("unknown role 'root'"));
}

TEST(RoleTable, AuthorizeRefusesWithTheRoleNeeded) {
  Identity viewer{"tech-07", Role::Viewer, ""};
  EXPECT_TRUE(authorize(viewer, "/mvhsi.v1.Daemon/GetStatus").ok());
  const Status st = authorize(viewer, "/mvhsi.v1.Captures/StartCapture");
  EXPECT_EQ(st.code(), absl::StatusCode::kPermissionDenied);
  EXPECT_THAT(messageOf(st),
              HasSubstr("'tech-07' has the role viewer; Captures/StartCapture needs operator"));
  EXPECT_EQ(authorize(viewer, "/mvhsi.v1.Captures/Nope").code(), absl::StatusCode::kPermissionDenied);
  EXPECT_TRUE(authorize(Identity{"boss", Role::Admin, ""}, "/mvhsi.v1.Scenes/LoadScene").ok());
  EXPECT_TRUE(authorize(Identity{}, "/mvhsi.v1.Scenes/LoadScene").ok());  // no auth configured
}

TEST(RoleTable, CertificateRoleIsTheLowestOuRole) {
  EXPECT_EQ(roleFromSubject("CN=tech-07,OU=operator,O=Lab"), Role::Operator);
  EXPECT_EQ(roleFromSubject("CN=x,OU=admin,OU=viewer"), Role::Viewer);
  EXPECT_EQ(roleFromSubject("CN=x,OU=Radiology"), std::nullopt);
  EXPECT_EQ(roleFromSubject("CN=OU\\=admin"), std::nullopt);
}

class TokenFileTest : public testing::TempDirTest {};

TEST_F(TokenFileTest, AddStoresOnlyTheDigestInAPrivateFile) {
  const fs::path file = dir_ / "tokens";
  auto token = addToken(file, "tech-07", Role::Operator, "2026-12-24T13:00:00Z");
  ASSERT_TRUE(token.ok()) << token.status();
  EXPECT_THAT(*token, ::testing::MatchesRegex("mvhsi_[A-Za-z0-9_-]{43}"));
  const std::string text = *readFile(file);
  EXPECT_EQ(text.find(*token), std::string::npos);
  EXPECT_THAT(text, HasSubstr("tech-07 operator " + tokenDigest(*token) + " 2026-12-24T13:00:00Z"));
  struct stat st {};
  ASSERT_EQ(::stat(file.c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0600u);

  auto second = addToken(file, "viewer-1", Role::Viewer, "t");
  ASSERT_TRUE(second.ok());
  EXPECT_NE(*second, *token);
  EXPECT_EQ(addToken(file, "tech-07", Role::Admin, "t").status().code(), absl::StatusCode::kAlreadyExists);
  EXPECT_FALSE(addToken(file, "Jane Doe", Role::Admin, "t").ok());  // a handle, not a person's name

  auto entries = loadTokensFile(file);
  ASSERT_TRUE(entries.ok());
  ASSERT_EQ(entries->size(), 2u);
  EXPECT_EQ(matchToken(*entries, *token)->name, "tech-07");
  EXPECT_EQ(matchToken(*entries, *second)->role, Role::Viewer);
  EXPECT_FALSE(matchToken(*entries, *token + "x"));

  ASSERT_TRUE(revokeToken(file, "tech-07").ok());
  EXPECT_EQ(revokeToken(file, "tech-07").code(), absl::StatusCode::kNotFound);
  EXPECT_FALSE(matchToken(*loadTokensFile(file), *token));
}

TEST_F(TokenFileTest, StoreSeesChangesAndRefusesAReadableFile) {
  const fs::path file = dir_ / "tokens";
  auto a = addToken(file, "a", Role::Viewer, "t");
  ASSERT_TRUE(a.ok());
  auto store = TokenStore::open(file);
  ASSERT_TRUE(store.ok()) << store.status();
  EXPECT_EQ((*(*store)->lookup(*a))->name, "a");
  auto b = addToken(file, "b", Role::Admin, "t");
  ASSERT_TRUE(b.ok());
  EXPECT_EQ((*(*store)->lookup(*b))->role, Role::Admin);  // no restart needed
  ASSERT_TRUE(revokeToken(file, "a").ok());
  EXPECT_FALSE(*(*store)->lookup(*a));

  ::chmod(file.c_str(), 0644);
  const auto refused = (*store)->lookup(*b);
  EXPECT_EQ(refused.status().code(), absl::StatusCode::kPermissionDenied);
  EXPECT_THAT(messageOf(refused.status()), HasSubstr("chmod 600"));
  EXPECT_FALSE(TokenStore::open(file).ok());
}

TEST_F(TokenFileTest, BadLinesNameTheFileAndLine) {
  EXPECT_THAT(messageOf(parseTokens("# c\na viewer abc t\n", "tokens").status()),
              HasSubstr("tokens:2: the digest must be 64 lowercase hex digits"));
  EXPECT_THAT(messageOf(parseTokens("a root " + std::string(64, 'a') + " t\n", "tokens").status()),
              HasSubstr("tokens:1: unknown role 'root'"));
  const std::string line = "a viewer " + std::string(64, 'a') + " t\n";
  EXPECT_THAT(messageOf(parseTokens(line + line, "tokens").status()), HasSubstr("appears twice"));
  EXPECT_THAT(messageOf(parseTokens("a viewer\n", "tokens").status()), HasSubstr("expected 4 fields"));
}

class ListenSecurityTest : public testing::TempDirTest {};

TEST_F(ListenSecurityTest, LoopbackIsOpenAnythingElseNeedsTlsAndClientAuth) {
  EXPECT_TRUE(isLoopbackListen("127.0.0.1:50051"));
  EXPECT_TRUE(isLoopbackListen("localhost:1"));
  EXPECT_TRUE(isLoopbackListen("[::1]:50051"));
  EXPECT_TRUE(isLoopbackListen("unix:/run/mvhsi.sock"));
  EXPECT_FALSE(isLoopbackListen("0.0.0.0:50051"));
  EXPECT_FALSE(isLoopbackListen("[::]:50051"));
  EXPECT_FALSE(isLoopbackListen("127.0.0.1.evil.example:1"));
  EXPECT_FALSE(isLoopbackListen("10.1.2.3:50051"));

  ServerConfig c;
  EXPECT_TRUE(checkListenSecurity("127.0.0.1:0", c).ok());
  Status st = checkListenSecurity("0.0.0.0:50051", c);
  EXPECT_EQ(st.code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_THAT(messageOf(st), HasSubstr("not a loopback address: serving beyond this host needs TLS"));
  c.tls_cert = "s.crt";
  EXPECT_THAT(messageOf(checkListenSecurity("0.0.0.0:1", c)), HasSubstr("--tls-cert needs --tls-key"));
  c.tls_key = "s.key";
  EXPECT_THAT(messageOf(checkListenSecurity("0.0.0.0:1", c)), HasSubstr("clients must authenticate"));
  c.tokens = "tokens";
  EXPECT_TRUE(checkListenSecurity("0.0.0.0:1", c).ok());
  ServerConfig ca_only;
  ca_only.tls_client_ca = "ca.crt";
  EXPECT_THAT(messageOf(checkListenSecurity("127.0.0.1:1", ca_only)), HasSubstr("needs TLS"));
}

TEST_F(ListenSecurityTest, MissingOrWrongFilesAreNamed) {
  ServerConfig c;
  c.tls_cert = dir_ / "server.crt";
  c.tls_key = dir_ / "server.key";
  c.tokens = dir_ / "tokens";
  ASSERT_TRUE(addToken(c.tokens, "a", Role::Viewer, "t").ok());
  auto st = loadServerSecurity("0.0.0.0:0", c).status();
  EXPECT_THAT(messageOf(st), HasSubstr("TLS private key " + c.tls_key.string() + " does not exist"));
  ASSERT_TRUE(writeFileAtomic(c.tls_key, "not a key", 0600).ok());
  ASSERT_TRUE(writeFileAtomic(c.tls_cert, "not a certificate").ok());
  EXPECT_THAT(messageOf(loadServerSecurity("0.0.0.0:0", c).status()), HasSubstr("holds no PEM certificate"));
  ::chmod(c.tls_key.c_str(), 0644);
  EXPECT_THAT(messageOf(loadServerSecurity("0.0.0.0:0", c).status()), HasSubstr("has mode 0644"));
}

class AuditLogTest : public testing::TempDirTest {
 protected:
  std::shared_ptr<spdlog::logger> log_ =
      std::make_shared<spdlog::logger>("test", std::make_shared<spdlog::sinks::null_sink_mt>());
  SteadyClock clock_;
};

TEST_F(AuditLogTest, LinesChainAcrossRestartsAndEditsAreFound) {
  const fs::path file = dir_ / "audit.log";
  std::string head;
  {
    auto audit = AuditLog::open(file, clock_, log_);
    ASSERT_TRUE(audit.ok()) << audit.status();
    AuditRecord r;
    r.principal = "tech-07";
    r.peer = "ipv4:10.1.2.3:5000";
    r.rpc = "Captures/DeleteCapture";
    r.phase = "finished";
    r.request = {{"id", "20261224-130000-ab12"}};
    r.outcome = "OK";
    (*audit)->record(r);
    r.outcome = "PERMISSION_DENIED";
    r.message = "needs admin";
    (*audit)->record(r);
    head = (*audit)->head();
  }
  struct stat st {};
  ASSERT_EQ(::stat(file.c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0007, 0u);  // never readable by others
  {
    auto audit = AuditLog::open(file, clock_, log_);
    ASSERT_TRUE(audit.ok());
    (*audit)->note("stopped");
  }
  auto report = verifyChainFile(file);
  ASSERT_TRUE(report.ok());
  EXPECT_TRUE(report->intact());
  ASSERT_EQ(report->lines, 5u);  // opened, 2 records, opened, stopped
  EXPECT_THAT(report->records[1], HasSubstr(R"("principal":"tech-07","peer":"ipv4:10.1.2.3:5000")"));
  EXPECT_THAT(report->records[1], HasSubstr(R"("request":{"id":"20261224-130000-ab12"},"outcome":"OK")"));
  EXPECT_THAT(report->records[3], HasSubstr(R"("head_before":")" + head));

  std::string text = *readFile(file);
  const std::string edited = std::string(text).replace(text.find("PERMISSION_DENIED"), 17, "OK");
  EXPECT_EQ(verifyChain(edited).breaks.at(0).line, 3u);
  const size_t l2 = text.find('\n') + 1, l3 = text.find('\n', l2) + 1;
  const std::string removed = text.substr(0, l2) + text.substr(l3);
  EXPECT_EQ(verifyChain(removed).breaks.at(0).line, 2u);
}

TEST_F(AuditLogTest, ReopeningABrokenLogSaysWhereAndGoesOn) {
  const fs::path file = dir_ / "audit.log";
  { ASSERT_TRUE(AuditLog::open(file, clock_, log_).ok()); }
  std::string text = *readFile(file);
  text.insert(0, "forged line\n");
  ASSERT_TRUE(writeFileAtomic(file, text, 0640).ok());
  auto audit = AuditLog::open(file, clock_, log_);
  ASSERT_TRUE(audit.ok());
  const auto report = verifyChainFile(file);
  ASSERT_TRUE(report.ok());
  EXPECT_THAT(report->records.back(), HasSubstr(R"("broken_at_line":1)"));
}

TEST(StreamLimits, PerClientAndTotal) {
  StreamLimits limits(3, 2);
  auto a1 = limits.acquire("a"), a2 = limits.acquire("a");
  ASSERT_TRUE(a1.ok() && a2.ok());
  const auto a3 = limits.acquire("a");
  EXPECT_EQ(a3.status().code(), absl::StatusCode::kResourceExhausted);
  EXPECT_THAT(messageOf(a3.status()), HasSubstr("a already has 2 open streams"));
  auto b1 = limits.acquire("b");
  ASSERT_TRUE(b1.ok());
  EXPECT_THAT(messageOf(limits.acquire("c").status()), HasSubstr("already serves 3 streams"));
  EXPECT_EQ(limits.open(), 3);
  { auto gone = std::move(*a1); }
  EXPECT_EQ(limits.openBy("a"), 1);
  EXPECT_TRUE(limits.acquire("c").ok());  // released again at once
  EXPECT_EQ(limits.open(), 2);
}

// The unit's LimitNOFILE leaves room for the default stream limits; a lower hard limit stops mvhsid at start.
TEST(StreamLimits, DescriptorLimitAgreesWithTheStreamLimits) {
  auto unit = readFile(std::string(MVHSI_TEST_SOURCE_DIR) + "/systemd/mvhsid.service");
  ASSERT_TRUE(unit.ok());
  const size_t at = unit->find("\nLimitNOFILE=");
  ASSERT_NE(at, std::string::npos);
  const int limit = std::stoi(unit->substr(at + 13));
  EXPECT_GE(limit, descriptorsNeeded(ServerConfig{}));

  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    // A low soft limit under a high enough hard one is raised …
    ServerConfig small;
    small.max_streams = 8;
    small.max_streams_per_client = 8;
    rlimit lim{100, 400};
    ::setrlimit(RLIMIT_NOFILE, &lim);
    const bool raised = ensureDescriptors(small).ok() && ::getrlimit(RLIMIT_NOFILE, &lim) == 0 &&
                        lim.rlim_cur == rlim_t(descriptorsNeeded(small));
    // … a hard limit below the need stops the start, saying what to change.
    lim = {200, 200};
    ::setrlimit(RLIMIT_NOFILE, &lim);
    const Status st = ensureDescriptors(ServerConfig{});
    const bool said_why = messageOf(st).find("raise LimitNOFILE=") != std::string::npos;
    ::_exit(raised && st.code() == absl::StatusCode::kFailedPrecondition && said_why ? 0 : 1);
  }
  int status = 0;
  ASSERT_EQ(::waitpid(child, &status, 0), child);
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0);
}

}  // namespace
}  // namespace mvhsi::daemon
