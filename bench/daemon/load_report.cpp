// SPDX-License-Identifier: Apache-2.0
// Load on the real mvhsid over loopback: N clients (100 by default), each on its own connection, poll the
// status, stream the running capture's progress or download files of finished captures, while a fixed number
// of captures runs back to back (zero-latency simulated rig). Prints p50/p99/max per request kind, the error
// count and the daemon's resident memory (VmRSS) from after the first capture under load to the end.
// `--check` exits 1 on any error or on RSS growth above `--max-rss-growth-mib` (a report, not a timed test:
// the latencies are printed, never asserted).
#include <grpcpp/grpcpp.h>

#include <algorithm>
#include <atomic>
#include <cstdio>
#include <map>
#include <mutex>

#include "core/base/atomic_file.h"
#include "core/base/sha256.h"
#include "mvhsi/v1/captures.grpc.pb.h"
#include "mvhsi/v1/daemon.grpc.pb.h"
#include "tests/integration/processes.h"

namespace {

namespace fs = std::filesystem;
namespace pb = mvhsi::v1;
using Clk = std::chrono::steady_clock;

struct Options {
  std::string mvhsid;
  int clients = 100;
  int captures = 10;
  double max_rss_growth_mib = 64;
  bool check = false;
};

// Every client is on one host, so without tokens they are one principal to the stream limits: the per-client
// limit is raised to the total for the load (docs/security.md, "Bounded resources").
constexpr const char* kRig = R"(
rig: {name: load-rig}
simulation: {renderer: synthetic, seed: 5, zero_latency: true}
devices:
  dslr: {backend: sim, width: 1072, height: 712}
  ccd: {backend: sim, width: 672, height: 512}
  lctf: {backend: sim}
  lamp: {backend: sim}
sequencer: {wavelengths_nm: [520, 540, 560, 580, 600], exposure_s: 0.05}
storage: {reserve_mb: 1}
processing: {enabled: false}
server: {max_streams: 256, max_streams_per_client: 256}
)";

enum class Kind { kStatus, kProgress, kDownload };
constexpr std::array<const char*, 3> kKindNames = {"GetStatus", "WatchCapture (first event)",
                                                   "DownloadFile (whole file)"};

// What all clients saw; one lock, taken once per request.
class Tally {
 public:
  void latency(Kind k, Clk::duration d) {
    std::lock_guard lock(mu_);
    ms_[size_t(k)].push_back(std::chrono::duration<double, std::milli>(d).count());
  }
  void bytes(uint64_t n) { bytes_.fetch_add(n); }
  void error(Kind k, const std::string& what) {
    std::lock_guard lock(mu_);
    if (errors_.size() < 10) errors_.push_back(std::string(kKindNames[size_t(k)]) + ": " + what);
    ++error_count_;
  }
  int errorCount() {
    std::lock_guard lock(mu_);
    return error_count_;
  }
  void print() {
    std::lock_guard lock(mu_);
    std::printf("%-28s %8s %10s %10s %10s\n", "request", "count", "p50 ms", "p99 ms", "max ms");
    for (size_t k = 0; k < ms_.size(); ++k) {
      auto& v = ms_[k];
      std::sort(v.begin(), v.end());
      auto at = [&](double q) {
        return v.empty() ? 0.0 : v[std::min(v.size() - 1, size_t(q * double(v.size())))];
      };
      std::printf("%-28s %8zu %10.2f %10.2f %10.2f\n", kKindNames[k], v.size(), at(0.5), at(0.99),
                  v.empty() ? 0.0 : v.back());
    }
    std::printf("downloaded %.1f MiB; errors %d\n", double(bytes_.load()) / (1 << 20), error_count_);
    for (const auto& e : errors_) std::printf("  error: %s\n", e.c_str());
  }

 private:
  std::mutex mu_;
  std::array<std::vector<double>, 3> ms_;
  std::vector<std::string> errors_;
  int error_count_ = 0;
  std::atomic<uint64_t> bytes_{0};
};

double rssMib(pid_t pid) {
  const std::string status = mvhsi::testing::slurp(fmt::format("/proc/{}/status", pid));
  const auto at = status.find("VmRSS:");
  return at == std::string::npos ? 0.0 : std::stod(status.substr(at + 6)) / 1024.0;
}

std::string describe(const grpc::Status& s) {
  return fmt::format("{} {}", int(s.error_code()), s.error_message());
}

void pollStatus(pb::Daemon::Stub& d, Tally& t) {
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(10));
  pb::DaemonStatus s;
  const auto t0 = Clk::now();
  const grpc::Status st = d.GetStatus(&ctx, {}, &s);
  if (!st.ok()) return t.error(Kind::kStatus, describe(st));
  t.latency(Kind::kStatus, Clk::now() - t0);
  std::this_thread::sleep_for(std::chrono::milliseconds(100));  // a client polling at 10 Hz
}

// Follows the running capture to its end; the latency is the time to its first event.
void followProgress(pb::Daemon::Stub& d, pb::Captures::Stub& c, Tally& t) {
  grpc::ClientContext sctx;
  sctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(10));
  pb::DaemonStatus s;
  if (const grpc::Status st = d.GetStatus(&sctx, {}, &s); !st.ok())
    return t.error(Kind::kStatus, describe(st));
  if (s.capture_id().empty()) return std::this_thread::sleep_for(std::chrono::milliseconds(20));
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(60));
  pb::WatchCaptureRequest req;
  req.set_id(s.capture_id());
  const auto t0 = Clk::now();
  auto reader = c.WatchCapture(&ctx, req);
  pb::CaptureEvent e;
  bool first = true;
  while (reader->Read(&e)) {
    if (first) t.latency(Kind::kProgress, Clk::now() - t0);
    first = false;
  }
  if (const grpc::Status st = reader->Finish(); !st.ok()) t.error(Kind::kProgress, describe(st));
}

// Downloads one file of the newest finished capture and checks it against the daemon's checksum.
void downloadOne(pb::Captures::Stub& c, Tally& t, int n) {
  grpc::ClientContext lctx;
  lctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(10));
  pb::ListCapturesRequest lreq;
  lreq.set_state("complete");
  lreq.set_limit(1);
  pb::ListCapturesResponse list;
  if (const grpc::Status st = c.ListCaptures(&lctx, lreq, &list); !st.ok())
    return t.error(Kind::kDownload, "ListCaptures: " + describe(st));
  if (list.captures().empty()) return std::this_thread::sleep_for(std::chrono::milliseconds(20));
  const std::string id = list.captures(0).id();
  grpc::ClientContext gctx;
  gctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(10));
  pb::GetCaptureRequest greq;
  greq.set_id(id);
  pb::Capture cap;
  if (const grpc::Status st = c.GetCapture(&gctx, greq, &cap); !st.ok())
    return t.error(Kind::kDownload, "GetCapture: " + describe(st));
  if (cap.files().empty()) return t.error(Kind::kDownload, id + " lists no files");
  const std::string path = cap.files(n % cap.files_size()).path();
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(60));
  pb::DownloadFileRequest req;
  req.set_capture_id(id);
  req.set_path(path);
  const auto t0 = Clk::now();
  auto reader = c.DownloadFile(&ctx, req);
  pb::FileChunk chunk;
  std::string data, sha;
  while (reader->Read(&chunk)) {
    if (sha.empty()) sha = chunk.sha256();
    data += chunk.data();
  }
  if (const grpc::Status st = reader->Finish(); !st.ok())
    return t.error(Kind::kDownload, id + "/" + path + ": " + describe(st));
  t.latency(Kind::kDownload, Clk::now() - t0);
  t.bytes(data.size());
  if (!sha.empty() && mvhsi::sha256Hex(data) != sha) t.error(Kind::kDownload, id + "/" + path + ": checksum");
}

// One client: its own connection, one kind of work, until `stop`.
void client(const std::string& addr, int i, const std::atomic<bool>& stop, Tally& t) {
  grpc::ChannelArguments args;
  args.SetInt("grpc.channel_id", i);  // a connection of its own
  auto ch = grpc::CreateCustomChannel(addr, grpc::InsecureChannelCredentials(), args);
  auto d = pb::Daemon::NewStub(ch);
  auto c = pb::Captures::NewStub(ch);
  const Kind kind = Kind(i % 3);
  for (int n = 0; !stop.load(); ++n) {
    if (kind == Kind::kStatus) pollStatus(*d, t);
    if (kind == Kind::kProgress) followProgress(*d, *c, t);
    if (kind == Kind::kDownload) downloadOne(*c, t, n);
  }
}

// One capture to its end; false (and an error) unless it ends OK.
bool capture(pb::Captures::Stub& c, Tally& t) {
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(120));
  pb::StartCaptureRequest req;
  req.set_skip_processing(true);
  auto reader = c.StartCapture(&ctx, req);
  pb::CaptureEvent e;
  while (reader->Read(&e)) {
  }
  const grpc::Status st = reader->Finish();
  if (!st.ok()) t.error(Kind::kProgress, "StartCapture: " + describe(st));
  return st.ok();
}

std::optional<Options> parse(int argc, char** argv) {
  Options o;
  o.mvhsid = (fs::read_symlink("/proc/self/exe").parent_path() / "../../daemon/mvhsid").string();
  for (int i = 1; i < argc; ++i) {
    const std::string k = argv[i];
    const char* v = i + 1 < argc ? argv[i + 1] : nullptr;
    if (k == "--check") {
      o.check = true;
      continue;
    }
    if (!v) return std::nullopt;
    ++i;
    if (k == "--mvhsid")
      o.mvhsid = v;
    else if (k == "--clients")
      o.clients = std::max(1, std::atoi(v));
    else if (k == "--captures")
      o.captures = std::max(2, std::atoi(v));
    else if (k == "--max-rss-growth-mib")
      o.max_rss_growth_mib = std::atof(v);
    else
      return std::nullopt;
  }
  return o;
}

}  // namespace

int main(int argc, char** argv) {
  const auto opt = parse(argc, argv);
  if (!opt) {
    std::fprintf(stderr,
                 "usage: load_report [--clients N] [--captures N] [--max-rss-growth-mib M] [--check] "
                 "[--mvhsid PATH]\n");
    return 2;
  }
  const fs::path dir = fs::temp_directory_path() / fmt::format("mvhsi-load-{}", ::getpid());
  fs::remove_all(dir);
  fs::create_directories(dir);
  if (auto st = mvhsi::writeFileAtomic(dir / "rig.yaml", kRig); !st.ok()) {
    std::fprintf(stderr, "%s\n", std::string(st.message()).c_str());
    return 1;
  }
  auto daemon = mvhsi::testing::startMvhsid(opt->mvhsid, dir / "rig.yaml", dir / "data", dir);
  if (daemon.server.empty()) {
    std::fprintf(stderr, "mvhsid did not start: %s\n", daemon.process->err().c_str());
    return 1;
  }
  const pid_t pid = daemon.process->pid();
  Tally tally;
  std::atomic<bool> stop{false};
  const double rss_idle = rssMib(pid);
  std::vector<std::thread> clients;
  for (int i = 0; i < opt->clients; ++i)
    clients.emplace_back(client, daemon.server, i, std::cref(stop), std::ref(tally));
  auto c = pb::Captures::NewStub(grpc::CreateChannel(daemon.server, grpc::InsecureChannelCredentials()));
  // The first capture under load brings the heap to its working size; growth is measured from there.
  const auto t0 = Clk::now();
  int ok = capture(*c, tally);
  const double rss_loaded = rssMib(pid);
  double rss_max = rss_loaded;
  for (int n = 1; n < opt->captures; ++n) {
    ok += capture(*c, tally);
    rss_max = std::max(rss_max, rssMib(pid));
  }
  const double wall_s = std::chrono::duration<double>(Clk::now() - t0).count();
  stop.store(true);
  for (auto& t : clients) t.join();
  const double rss_end = rssMib(pid);
  const bool alive = daemon.process->running();
  daemon.process->signal(SIGTERM);
  const auto code = daemon.process->wait(std::chrono::seconds(20));

  std::printf(
      "mvhsid under load: %d clients (one connection each; a third each polling status at 10 Hz, "
      "following progress, downloading), %d captures back to back (%d ok) in %.1f s\n",
      opt->clients, opt->captures, ok, wall_s);
  tally.print();
  const double growth = rss_end - rss_loaded;
  std::printf(
      "mvhsid VmRSS: %.1f MiB idle, %.1f after the first capture under load, max %.1f, %.1f at the "
      "end: growth %.1f MiB (bound %.0f)\n",
      rss_idle, rss_loaded, rss_max, rss_end, growth, opt->max_rss_growth_mib);
  std::printf("mvhsid %s during the load; SIGTERM exit %s\n", alive ? "stayed up" : "DIED",
              code ? std::to_string(*code).c_str() : "timed out");
  std::error_code ec;
  fs::remove_all(dir, ec);
  if (!opt->check) return 0;
  const bool pass = tally.errorCount() == 0 && ok == opt->captures && alive && code == 0 &&
                    growth <= opt->max_rss_growth_mib;
  std::printf("check: %s\n", pass ? "pass" : "FAIL");
  return pass ? 0 : 1;
}
