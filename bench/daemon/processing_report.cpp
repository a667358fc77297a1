// SPDX-License-Identifier: Apache-2.0
// processing_report: the daemon's post-capture processing of one real capture, timed the way mvhsid runs it
// (daemon/processing: ProcessingRunner, its checks and its files.json included), alternately
//   cold  a new `mvhsi fuse` process per capture (processing.worker: false, or any processing.command)
//   warm  the `mvhsi fuse --serve` worker mvhsid keeps between captures (its default)
// with the time of each stage (from the progress lines; "daemon" is the runner's own work after the done
// line: raw-file checksums, files.json, the rename), and, in the same run, the in-process reconstruction of
// the same shot with prepared tables (Reconstructor::reconstruct, what bench_recon times), cold and warm.
// With --before PATH a third column runs another build's mvhsi cold (the per-capture process mvhsid started
// before the worker), alternately with the other two. The capture (and its reference capture) is copied to
// a temporary data root first.
// usage: processing_report --capture DIR --rig RIG.yml [--mvhsi PATH] [--before PATH] [--runs N]
#include <spdlog/sinks/null_sink.h>
#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <map>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "core/capture/manifest.h"
#include "core/pipeline/pipeline.h"
#include "core/recon/capture.h"
#include "core/recon/reconstructor.h"
#include "core/views/rig.h"
#include "daemon/processing/processing_runner.h"

namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;
using mvhsi::daemon::ProcessingConfig;
using mvhsi::daemon::ProcessingJob;
using mvhsi::daemon::ProcessingRunner;

double secondsBetween(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}

double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]);
}

// One processing run: total and per-stage seconds. A stage is the progress stage, the reconstruction split
// by its messages (read, prepare, match, write).
struct Timed {
  double total_s = 0;
  double cpu_s = 0;  // of the processing process(es) during the run
  std::map<std::string, double> stage_s;
  std::string state;
};

std::string stageKey(const mvhsi::daemon::ProcessingProgress& p) {
  if (p.stage != "reconstruction") return p.stage;
  const std::string first = p.message.substr(0, p.message.find(' '));
  if (first == "reconstructing") return "reconstruction: read shot";
  if (first == "rectifying") return "reconstruction: prepare rig";
  if (first == "matching") return "reconstruction: match+fill+mesh";
  return "reconstruction: write";
}

// CPU seconds (user + system) so far of this process's reaped children and, when given, of the live process
// `pid` (the warm worker).
double cpuSeconds(pid_t pid) {
  rusage ru{};
  ::getrusage(RUSAGE_CHILDREN, &ru);
  double s = double(ru.ru_utime.tv_sec + ru.ru_stime.tv_sec) +
             1e-6 * double(ru.ru_utime.tv_usec + ru.ru_stime.tv_usec);
  if (pid > 0) {
    std::ifstream stat(fmt::format("/proc/{}/stat", pid));
    std::string text((std::istreambuf_iterator<char>(stat)), std::istreambuf_iterator<char>());
    std::istringstream fields(text.substr(text.rfind(')') + 2));
    std::string f;
    double ticks = 0;
    for (int i = 3; i <= 15 && fields >> f; ++i)
      if (i >= 14) ticks += std::stod(f);  // utime, stime
    s += ticks / double(::sysconf(_SC_CLK_TCK));
  }
  return s;
}

// The warm worker: this process's child running `mvhsi fuse --serve`; 0 when there is none.
pid_t workerPid() {
  std::ifstream children(fmt::format("/proc/{}/task/{}/children", ::getpid(), ::getpid()));
  for (pid_t pid; children >> pid;) {
    std::ifstream cmdline(fmt::format("/proc/{}/cmdline", pid));
    const std::string c((std::istreambuf_iterator<char>(cmdline)), std::istreambuf_iterator<char>());
    if (c.find("--serve") != std::string::npos) return pid;
  }
  return 0;
}

Timed runOnce(ProcessingRunner& runner, const ProcessingJob& job, bool warm) {
  const pid_t worker = warm ? workerPid() : 0;
  const double cpu0 = cpuSeconds(worker);
  std::vector<std::pair<std::string, Clock::time_point>> starts;
  std::optional<Clock::time_point> done_at;
  const auto t0 = Clock::now();
  const auto outcome = runner.run(job, [&](const mvhsi::daemon::ProcessingProgress& p) {
    if (p.stage.empty()) {  // the done line
      done_at = Clock::now();
      return;
    }
    const std::string key = stageKey(p);
    if (starts.empty() || starts.back().first != key) starts.emplace_back(key, Clock::now());
  });
  const auto t1 = Clock::now();
  Timed t;
  t.total_s = secondsBetween(t0, t1);
  t.cpu_s = cpuSeconds(worker) - cpu0;
  t.state = std::string(mvhsi::capture::toString(outcome.state));
  if (!outcome.error.empty()) t.state += ": " + outcome.error;
  if (starts.empty()) return t;
  t.stage_s["start-up"] = secondsBetween(t0, starts.front().second);
  const auto end_of_stages = done_at.value_or(t1);
  for (size_t i = 0; i < starts.size(); ++i)
    t.stage_s[starts[i].first] +=
        secondsBetween(starts[i].second, i + 1 < starts.size() ? starts[i + 1].second : end_of_stages);
  t.stage_s["daemon"] = secondsBetween(end_of_stages, t1);
  return t;
}

// Copies capture `dir` (without processed output) into root/captures/.
void copyCapture(const fs::path& dir, const fs::path& root) {
  const fs::path to = root / "captures" / dir.filename();
  fs::create_directories(to);
  for (const auto& e : fs::directory_iterator(dir)) {
    if (e.path().filename().string().rfind("processed", 0) == 0) continue;
    fs::copy(e.path(), to / e.path().filename(), fs::copy_options::recursive);
  }
}

// The in-process reconstruction of the capture's shot: seconds for the first and the second call.
std::pair<double, double> inProcessReconstruction(const fs::path& capture, const fs::path& rig_path) {
  auto rig = mvhsi::views::readRig(rig_path);
  auto in = mvhsi::recon::readCapture(capture);
  if (!rig.ok() || !in.ok()) return {0, 0};
  mvhsi::recon::ReconstructionOptions o;
  o.mesh_step = mvhsi::pipeline::kSurfaceMeshStep;  // as `mvhsi fuse`
  auto rec = mvhsi::recon::Reconstructor::create(*rig, o);
  if (!rec.ok()) return {0, 0};
  double s[2] = {0, 0};
  for (double& v : s) {
    const auto t0 = Clock::now();
    (void)(*rec)->reconstruct(in->image);
    v = secondsBetween(t0, Clock::now());
  }
  return {s[0], s[1]};
}

}  // namespace

int main(int argc, char** argv) {
  fs::path capture, rig, before,
      mvhsi = fs::read_symlink("/proc/self/exe").parent_path() / "../../tools/mvhsi/mvhsi";
  int runs = 3;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string k = argv[i], v = argv[i + 1];
    if (k == "--capture") capture = fs::absolute(v);
    if (k == "--rig") rig = fs::absolute(v);
    if (k == "--mvhsi") mvhsi = v;
    if (k == "--before") before = fs::absolute(v);
    if (k == "--runs") runs = std::max(1, std::atoi(v.c_str()));
  }
  if (capture.empty() || rig.empty()) {
    std::fprintf(stderr,
                 "usage: processing_report --capture DIR --rig RIG.yml [--mvhsi PATH] [--before PATH] "
                 "[--runs N]\n");
    return 2;
  }
  mvhsi = fs::weakly_canonical(mvhsi);
  auto manifest = mvhsi::capture::readManifest(capture);
  if (!manifest.ok()) {
    std::fprintf(stderr, "%s\n", std::string(manifest.status().message()).c_str());
    return 1;
  }
  const fs::path root = fs::temp_directory_path() / fmt::format("processing_report-{}", ::getpid());
  copyCapture(capture, root);
  if (!manifest->references_from.empty())
    copyCapture(capture.parent_path() / manifest->references_from, root);
  const ProcessingJob job{
      manifest->capture_id, root / "captures" / capture.filename(), root, manifest->files, {}};

  auto log = std::make_shared<spdlog::logger>("report", std::make_shared<spdlog::sinks::null_sink_mt>());
  ProcessingConfig cold_config;
  cold_config.command = ProcessingConfig::defaultCommand();
  cold_config.command[0] = mvhsi.string();
  cold_config.command.insert(cold_config.command.end(), {"--rig", rig.string()});
  ProcessingConfig warm_config = cold_config;
  warm_config.worker_command = ProcessingConfig::defaultWorkerCommand();
  warm_config.worker_command[0] = mvhsi.string();
  warm_config.worker_command.insert(warm_config.worker_command.end(), {"--rig", rig.string()});
  ProcessingConfig before_config = cold_config;
  if (!before.empty()) before_config.command[0] = before.string();
  ProcessingRunner cold(cold_config, log);
  ProcessingRunner warm(warm_config, log);
  ProcessingRunner previous(before_config, log);
  const int columns = before.empty() ? 2 : 3;
  const char* names[] = {"cold", "warm", "before"};
  // mvhsid starts its worker at start-up; it prepares the rig before the first capture arrives.
  std::this_thread::sleep_for(std::chrono::seconds(3));

  std::map<std::string, std::vector<double>> stages[3];
  std::vector<double> totals[3], cpu[3];
  for (int r = 0; r < runs; ++r) {
    for (int w = 0; w < columns; ++w) {
      const Timed t = runOnce(w == 0 ? cold : w == 1 ? warm : previous, job, w == 1);
      std::printf("run %d %-6s %6.2f s wall %6.2f s CPU  %s\n", r + 1, names[w], t.total_s, t.cpu_s,
                  t.state.c_str());
      cpu[w].push_back(t.cpu_s);
      std::fflush(stdout);
      totals[w].push_back(t.total_s);
      for (const auto& [k, s] : t.stage_s) stages[w][k].push_back(s);
    }
  }
  const auto [rec_first, rec_second] = inProcessReconstruction(job.capture_dir, rig);
  std::printf("\nmedian of %d runs, seconds        cold    warm%s\n", runs, columns > 2 ? "  before" : "");
  const auto row = [&](const char* name, const auto& value) {
    std::printf("  %-31s", name);
    for (int w = 0; w < columns; ++w) std::printf(" %7.2f", value(w));
    std::printf("\n");
  };
  for (const char* k : {"start-up", "oximetry", "reconstruction: read shot", "reconstruction: prepare rig",
                        "reconstruction: match+fill+mesh", "reconstruction: write", "registration", "fusion",
                        "write", "daemon"})
    row(k, [&](int w) { return median(stages[w][k]); });
  row("total (capture → processed)", [&](int w) { return median(totals[w]); });
  row("CPU of the processing process", [&](int w) { return median(cpu[w]); });
  std::printf(
      "in-process Reconstructor::reconstruct of this shot (bench_recon's measure): first %.2f s, "
      "warm %.2f s\n",
      rec_first, rec_second);
  std::error_code ec;
  fs::remove_all(root, ec);
  return 0;
}
