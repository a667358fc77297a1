// SPDX-License-Identifier: Apache-2.0
// stereo_cli_report: `mvhsi stereo` as a whole process (start-up, reading two PNGs, NCC matching, writing
// the PFM) against a program doing the same I/O with OpenCV StereoBM (this program with --stereobm: the same
// PNG reader, cv::StereoBM with the same 15×15 window and 128 disparities, the same PFM writer), on a
// 1429×1429 synthetic pair, alternately (so machine load hits both alike). Also the start-up alone of each
// (`mvhsi version`, this program with --noop). Medians of --runs N (default 7) and their ratio.
// usage: stereo_cli_report [--mvhsi PATH] [--runs N]
//        stereo_cli_report --stereobm LEFT.png RIGHT.png OUT.pfm   (the baseline program itself)
#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <string>
#include <vector>

#include "core/stereo/disparity_io.h"
#include "tests/core/support/synthetic_pair.h"

extern char** environ;

namespace {

namespace fs = std::filesystem;
constexpr int kWindow = 15, kDisparities = 128;

int stereoBm(const char* left_path, const char* right_path, const char* out_path) {
  const cv::Mat left = cv::imread(left_path, cv::IMREAD_GRAYSCALE);
  const cv::Mat right = cv::imread(right_path, cv::IMREAD_GRAYSCALE);
  if (left.empty() || right.empty()) return 1;
  cv::Mat raw;
  cv::StereoBM::create(kDisparities, kWindow)->compute(left, right, raw);
  cv::Mat disparity;
  raw.convertTo(disparity, CV_32F, 1.0 / 16);
  disparity.setTo(std::numeric_limits<float>::quiet_NaN(), raw < 0);
  return mvhsi::stereo::writePfm(out_path, disparity).ok() ? 0 : 1;
}

// Wall seconds of running argv to its end; < 0 when it fails.
double timedRun(const std::vector<std::string>& args) {
  std::vector<char*> argv;
  for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 1, "/dev/null", O_WRONLY, 0);
  const auto t0 = std::chrono::steady_clock::now();
  pid_t pid = 0;
  if (posix_spawn(&pid, argv[0], &actions, nullptr, argv.data(), environ) != 0) return -1;
  int status = 0;
  ::waitpid(pid, &status, 0);
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  posix_spawn_file_actions_destroy(&actions);
  return WIFEXITED(status) && WEXITSTATUS(status) == 0 ? s : -1;
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0 : v[v.size() / 2];
}

}  // namespace

int main(int argc, char** argv) {
  if (argc == 5 && std::string(argv[1]) == "--stereobm") return stereoBm(argv[2], argv[3], argv[4]);
  if (argc == 2 && std::string(argv[1]) == "--noop") return 0;
  const fs::path self = fs::read_symlink("/proc/self/exe");
  fs::path mvhsi = self.parent_path() / "../../tools/mvhsi/mvhsi";
  int runs = 7;
  for (int i = 1; i + 1 < argc; i += 2) {
    if (std::string(argv[i]) == "--mvhsi") mvhsi = argv[i + 1];
    if (std::string(argv[i]) == "--runs") runs = std::max(1, std::atoi(argv[i + 1]));
  }
  mvhsi = fs::weakly_canonical(mvhsi);
  const fs::path dir = fs::temp_directory_path() / ("stereo_cli_report-" + std::to_string(::getpid()));
  fs::create_directories(dir);
  mvhsi::stereo::SyntheticSensor sensor;
  sensor.size = cv::Size(1429, 1429);
  auto pair = mvhsi::stereo::renderSyntheticPair(mvhsi::stereo::sinusoidScene(60.0, 20.0, 300.0), sensor);
  if (!pair.ok()) return 1;
  const std::string L = (dir / "left.png").string(), R = (dir / "right.png").string();
  cv::imwrite(L, pair->left);
  cv::imwrite(R, pair->right);
  const std::vector<std::vector<std::string>> commands = {
      {mvhsi.string(), "stereo", "--left", L, "--right", R, "--out", (dir / "ncc.pfm").string(), "--window",
       std::to_string(kWindow), "--num-disparities", std::to_string(kDisparities)},
      {self.string(), "--stereobm", L, R, (dir / "bm.pfm").string()},
      {mvhsi.string(), "version"},
      {self.string(), "--noop"}};
  std::vector<std::vector<double>> t(commands.size());
  for (int r = 0; r < runs; ++r)
    for (size_t c = 0; c < commands.size(); ++c) t[c].push_back(timedRun(commands[c]));
  const double ncc = median(t[0]), bm = median(t[1]);
  std::printf("1429x1429, %dx%d window, %d disparities, median of %d runs (wall, whole process)\n", kWindow,
              kWindow, kDisparities, runs);
  std::printf("  mvhsi stereo (ncc)           %6.3f s\n", ncc);
  std::printf("  StereoBM program, same I/O   %6.3f s\n", bm);
  std::printf("  ratio                        %6.2f\n", bm > 0 ? ncc / bm : 0.0);
  std::printf("  start-up: mvhsi version %.3f s, this program --noop %.3f s\n", median(t[2]), median(t[3]));
  std::error_code ec;
  fs::remove_all(dir, ec);
  return 0;
}
