// SPDX-License-Identifier: Apache-2.0
#include "tests/core/support/sim_support.h"

#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <memory>
#include <mutex>

#include "core/base/sha256.h"
#include "core/io/json.h"
#include "core/io/tiff.h"
#include "sim/dslr_renderer.h"
#include "sim/rig.h"
#include "sim/scene_library.h"

namespace mvhsi::testing {

std::map<std::string, std::string> cleanParams() {
  return {{"dslr.defocus", "false"},
          {"dslr.lens_blur_px", "0"},
          {"dslr.diffraction", "false"},
          {"realism.specular", "false"}};
}

std::map<std::string, std::string> scaledParams(double f) {
  return {{"dslr.width", std::to_string(static_cast<int>(4288 / f))},
          {"dslr.height", std::to_string(static_cast<int>(2848 / f))},
          {"dslr.pixel_pitch_mm", fmt::format("{}", 0.0055 * f)},
          {"dslr.cx_offset_px", fmt::format("{}", 12.3 / f)},
          {"dslr.cy_offset_px", fmt::format("{}", -8.7 / f)}};
}

std::map<std::string, std::string> merged(std::map<std::string, std::string> a,
                                          const std::map<std::string, std::string>& b) {
  for (const auto& [k, v] : b) a[k] = v;
  return a;
}

std::string sourceTreeHash(const std::vector<std::string>& dirs) {
  namespace fs = std::filesystem;
  const char* src = std::getenv("MVHSI_SOURCE_DIR");
  std::vector<fs::path> files;
  std::error_code ec;
  for (const auto& dir : dirs) {
    if (!src) break;
    for (auto it = fs::recursive_directory_iterator(fs::path(src) / dir, ec);
         !ec && it != fs::recursive_directory_iterator(); it.increment(ec))
      if (it->is_regular_file(ec)) files.push_back(it->path());
  }
  if (files.empty()) {  // no source tree: this program itself
    const auto size = fs::file_size("/proc/self/exe", ec);
    const auto time =
        fs::last_write_time(fs::read_symlink("/proc/self/exe", ec), ec).time_since_epoch().count();
    return fmt::format("exe|{}|{}", size, time);
  }
  std::sort(files.begin(), files.end());
  std::string all;
  for (const auto& f : files) {
    std::ifstream in(f, std::ios::binary);
    all += f.lexically_relative(src).string() + "\n" + std::string(std::istreambuf_iterator<char>(in), {}) +
           "\n";
  }
  return sha256Hex(all);
}

namespace {

namespace fs = std::filesystem;

// Renders are the slow part of every acceptance test, and ctest runs each test case in its own process, so
// they are also kept on disk: <build>/test-cache/sim/<key>/, the key covering the scene, its parameters, the
// sources the renders come from (every file under sim/ and core/spectral/ in $MVHSI_SOURCE_DIR — not the
// built library, which embeds the git revision and so changes with every commit) and kRenderCacheVersion
// (bump it when this file changes how shots are rendered).
constexpr int kRenderCacheVersion = 3;

const std::string& rendererSourceHash() {
  static const std::string hash = sourceTreeHash({"sim", "core/spectral"});
  return hash;
}

fs::path cacheDir(const std::string& key) {
  const char* b = std::getenv("MVHSI_BUILD_DIR");
  const std::string id =
      sha256Hex(fmt::format("{}|{}|v{}", key, rendererSourceHash(), kRenderCacheVersion)).substr(0, 24);
  return fs::path(b ? b : fs::temp_directory_path().string()) / "test-cache" / "sim" / id;
}

bool loadCached(const fs::path& dir, SimScene* out) {
  auto meta = io::readJson(dir / "scene.json");
  if (!meta.ok()) return false;
  try {
    out->rig_truth = (*meta)["rig_truth"];
    out->scene_truth = (*meta)["scene_truth"];
    for (const auto& s : (*meta)["shots"]) {
      SimShot shot;
      shot.label = s["label"].get<std::string>();
      shot.truth = s["truth"];
      auto img = io::readTiff(dir / (shot.label + ".tiff"));
      if (!img.ok()) return false;
      shot.image = *img;
      for (auto [name, mat] :
           {std::pair{"view_id", &shot.view_id}, {"object_id", &shot.object_id}, {"point", &shot.point}}) {
        if (!s.value(std::string("has_") + name, false)) continue;
        auto m = io::readTiff(dir / (shot.label + "_" + name + ".tiff"));
        if (!m.ok()) return false;
        *mat = *m;
      }
      out->shots.push_back(std::move(shot));
    }
  } catch (const nlohmann::json::exception&) {
    return false;
  }
  return true;
}

void storeCached(const fs::path& dir, const SimScene& s) {
  std::error_code ec;
  const fs::path tmp = dir.string() + fmt::format(".tmp-{}", ::getpid());
  fs::create_directories(tmp, ec);
  if (ec) return;
  nlohmann::json meta = {
      {"rig_truth", s.rig_truth}, {"scene_truth", s.scene_truth}, {"shots", nlohmann::json::array()}};
  for (const auto& shot : s.shots) {
    if (!io::writeTiff(tmp / (shot.label + ".tiff"), shot.image).ok()) return;
    nlohmann::json j = {{"label", shot.label}, {"truth", shot.truth}};
    for (auto [name, mat] :
         {std::pair{"view_id", &shot.view_id}, {"object_id", &shot.object_id}, {"point", &shot.point}}) {
      if (mat->empty()) continue;
      // writeTiff stores B,G,R memory as R,G,B and readTiff swaps back: x,y,z read back as x,y,z.
      const cv::Mat& m = *mat;
      if (!io::writeTiff(tmp / (shot.label + "_" + name + ".tiff"), m).ok()) return;
      j[std::string("has_") + name] = true;
    }
    meta["shots"].push_back(j);
  }
  if (!io::writeJson(tmp / "scene.json", meta).ok()) return;
  fs::rename(tmp, dir, ec);  // another process may have won the race: then keep theirs
  if (ec) fs::remove_all(tmp, ec);
}

}  // namespace

StatusOr<const SimScene*> renderSimScene(const std::string& scene,
                                         const std::map<std::string, std::string>& params, bool truth_maps,
                                         uint64_t seed) {
  static std::mutex mutex;
  static std::map<std::string, std::unique_ptr<SimScene>> cache;
  std::string key = fmt::format("{}|{}|{}", scene, truth_maps, seed);
  for (const auto& [k, v] : params) key += "|" + k + "=" + v;
  std::lock_guard<std::mutex> lock(mutex);
  if (auto it = cache.find(key); it != cache.end()) return it->second.get();
  const fs::path dir = cacheDir(key);
  {
    auto cached = std::make_unique<SimScene>();
    if (loadCached(dir, cached.get())) {
      const SimScene* ptr = cached.get();
      cache[key] = std::move(cached);
      return ptr;
    }
  }
  MVHSI_ASSIGN_OR_RETURN(sim::SceneSetup setup, sim::SceneLibrary::builtin().load(scene, params));
  auto out = std::make_unique<SimScene>();
  out->rig_truth = sim::rigTruthJson(*setup.rig);
  out->scene_truth = setup.truth;
  const auto& p = setup.params;
  sim::DslrRenderer renderer;
  for (size_t i = 0; i < setup.shots.size(); ++i) {
    sim::DslrShotOptions o;
    o.shutter_s = p.number("dslr.shutter_s");
    o.aperture_f = p.number("dslr.aperture_f");
    o.iso = p.integer("dslr.iso");
    o.truth = truth_maps;
    o.seed = seed * 1000003ull + i;
    MVHSI_ASSIGN_OR_RETURN(sim::DslrShot ds, renderer.render(*setup.rig, *setup.shots[i].scene, o));
    SimShot s;
    s.label = setup.shots[i].label;
    s.image = ds.image;
    s.truth = setup.shots[i].truth;
    s.view_id = ds.view_id;
    s.object_id = ds.object_id;
    s.point = ds.point;
    out->shots.push_back(std::move(s));
  }
  storeCached(dir, *out);
  const SimScene* ptr = out.get();
  cache[key] = std::move(out);
  return ptr;
}

StatusOr<views::Rig> rigFromSimTruth(const nlohmann::json& t, double z_min, double z_max) {
  views::Rig rig;
  try {
    const auto& d = t.at("dslr");
    rig.camera.image_size = {d.at("width").get<int>(), d.at("height").get<int>()};
    rig.camera.K = cv::Matx33d(d.at("fx").get<double>(), d.at("skew").get<double>(), d.at("cx").get<double>(),
                               0, d.at("fy").get<double>(), d.at("cy").get<double>(), 0, 0, 1);
    for (int k = 0; k < 5; ++k) rig.camera.dist[k] = d.at("dist").at(static_cast<size_t>(k)).get<double>();
    for (const auto& m : t.at("mirrors")) {
      const int i = m.at("index").get<int>();
      const auto& n = m.at("normal");
      rig.mirrors[static_cast<size_t>(i)] = {
          cv::Vec3d(n[0].get<double>(), n[1].get<double>(), n[2].get<double>()),
          m.at("distance_mm").get<double>()};
    }
    const auto& far = t.at("tube").at("far_plane");
    const auto& fn = far.at("n");
    rig.tube.axis = cv::Vec3d(fn[0].get<double>(), fn[1].get<double>(), fn[2].get<double>());
    rig.tube.far_mm = far.at("d").get<double>();
    rig.tube.near_mm = t.at("tube").at("near_plane").at("d").get<double>();
    rig.tube.far_source = "sim truth";
  } catch (const nlohmann::json::exception& e) {
    return absl::InvalidArgumentError(fmt::format("rig truth JSON: {}", e.what()));
  }
  rig.volume = {z_min, z_max};
  rig.identity.id = "sim-truth";
  rig.layout = views::computeLayout(rig.camera, rig.mirrors, rig.tube);
  return rig;
}

}  // namespace mvhsi::testing
