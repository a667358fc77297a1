// SPDX-License-Identifier: Apache-2.0
#include "sim/scene_library.h"

#include <yaml-cpp/yaml.h>

#include "sim/scene_builders/builder.h"
#include "sim/tracer.h"

namespace mvhsi::sim {

namespace detail {
struct SceneBlob {
  const char* file;
  const char* text;
};
const SceneBlob* sceneBlobs(size_t* count);
}  // namespace detail

namespace {

Status parseParams(const YAML::Node& node, ParamSet* set, const std::string& source) {
  if (!node) return OkStatus();
  if (!node.IsMap()) return absl::InvalidArgumentError(fmt::format("{}: 'params' must be a map", source));
  for (const auto& kv : node) {
    ParamSpec s;
    s.name = kv.first.as<std::string>();
    const YAML::Node& v = kv.second;
    if (!v.IsMap() || !v["type"] || !v["default"]) {
      return absl::InvalidArgumentError(
          fmt::format("{}: parameter '{}' needs at least 'type' and 'default'", source, s.name));
    }
    const std::string type = v["type"].as<std::string>();
    if (type == "number")
      s.type = ParamType::Number;
    else if (type == "integer")
      s.type = ParamType::Integer;
    else if (type == "bool")
      s.type = ParamType::Bool;
    else if (type == "text")
      s.type = ParamType::Text;
    else
      return absl::InvalidArgumentError(
          fmt::format("{}: parameter '{}' has unknown type '{}'", source, s.name, type));
    s.default_value = v["default"].as<std::string>();
    if (v["doc"]) s.doc = v["doc"].as<std::string>();
    if (v["min"]) s.min = v["min"].as<double>();
    if (v["max"]) s.max = v["max"].as<double>();
    if (v["choices"]) s.choices = v["choices"].as<std::vector<std::string>>();
    set->declare(s);
    // Validate the default against its own range.
    MVHSI_RETURN_IF_ERROR(set->set(s.name, s.default_value, source));
  }
  return OkStatus();
}

StatusOr<ParamSet> paramsFor(const std::string& rig_yaml, const SceneFileInfo& f) {
  try {
    ParamSet p;
    const YAML::Node rig = YAML::Load(rig_yaml);
    MVHSI_RETURN_IF_ERROR(parseParams(rig["params"], &p, "sim/scenes/rig.yaml"));
    const YAML::Node sc = YAML::Load(f.source);
    const std::string src = "sim/scenes/" + f.name + ".yaml";
    MVHSI_RETURN_IF_ERROR(parseParams(sc["params"], &p, src));
    if (const YAML::Node d = sc["rig_defaults"]) {
      for (const auto& kv : d) {
        const std::string k = kv.first.as<std::string>();
        MVHSI_RETURN_IF_ERROR(p.set(k, kv.second.as<std::string>(), src + " rig_defaults"));
        // The changed default becomes this scene's documented default.
        auto specs = p.specs();
        for (auto& s : specs)
          if (s.name == k) {
            s.default_value = kv.second.as<std::string>();
            p.declare(s);
          }
      }
    }
    return p;
  } catch (const YAML::Exception& e) {
    return absl::InvalidArgumentError(fmt::format("sim/scenes/{}.yaml: {}", f.name, e.what()));
  }
}

}  // namespace

nlohmann::json projectPointsAllViews(const Rig& rig, const Scene& scene, int object,
                                     const std::vector<Vec3>& points) {
  const RigConfig& c = rig.config();
  const CameraModel& cam = c.dslr.camera;
  const Tracer tracer(rig, scene);
  nlohmann::json views = nlohmann::json::array();
  const int max_view = rig.tube().present() ? (c.max_bounces >= 2 ? 21 : 5) : 1;
  for (int id = 0; id < max_view; ++id) {
    int8_t ms[2];
    int count = 0;
    if (!viewMirrors(id, ms, &count)) continue;
    Mat3 m;
    Vec3 t;
    rig.tube().viewTransform(ms, count, &m, &t);
    nlohmann::json px = nlohmann::json::array();
    int visible = 0;
    for (const Vec3& p : points) {
      Vec2 uv;
      bool ok = cam.project(m * p + t, &uv) && uv.x() >= -0.5 && uv.y() >= -0.5 &&
                uv.x() <= cam.width - 0.5 && uv.y() <= cam.height - 0.5;
      if (ok) {
        Vec3 dir;
        ok = cam.pixelRay(uv, &dir);
        if (ok) {
          const Sample s = tracer.trace(Vec3::Zero(), dir, dir.z());
          ok = s.valid() && s.object == object && s.view == id && (s.hit.p - p).norm() < 1e-3;
        }
      }
      if (ok) {
        px.push_back({uv.x(), uv.y()});
        ++visible;
      } else {
        px.push_back(nullptr);
      }
    }
    views.push_back({{"id", id}, {"name", viewName(id)}, {"visible", visible}, {"pixels", px}});
  }
  return views;
}

std::shared_ptr<Scene> whiteReferenceScene(const Rig& rig) {
  auto scene = std::make_shared<Scene>();
  Material m;
  m.name = "white_reference";
  m.kind = SpectralKind::Spectralon;
  const int mi = scene->addMaterial(m);
  scene->addObject("white_reference",
                   std::make_unique<RectShape>(Mat3::Identity(), Vec3(0, 0, rig.config().target_distance_mm),
                                               -60, 60, -60, 60),
                   mi);
  const int bg = scene->addMaterial(matte("black_cloth", 0.03));
  scene->addObject(
      "black_cloth",
      std::make_unique<RectShape>(Mat3::Identity(), Vec3(0, 0, rig.config().target_distance_mm + 40), -2000,
                                  2000, -2000, 2000),
      bg, false);
  return scene;
}

const SceneLibrary& SceneLibrary::builtin() {
  // Immutable after first use (built from data compiled into the binary).
  static const SceneLibrary lib = [] {
    SceneLibrary l;
    size_t n = 0;
    const detail::SceneBlob* blobs = detail::sceneBlobs(&n);
    for (size_t i = 0; i < n; ++i) {
      if (std::string(blobs[i].file) == "rig.yaml") {
        l.rig_yaml_ = blobs[i].text;
        continue;
      }
      // Embedded files are checked by the tests; a defect here would be a build error.
      (void)l.addFile(blobs[i].text, std::string("sim/scenes/") + blobs[i].file);
    }
    return l;
  }();
  return lib;
}

Status SceneLibrary::addFile(const std::string& yaml_text, const std::string& source_name) {
  try {
    const YAML::Node n = YAML::Load(yaml_text);
    if (!n["name"] || !n["builder"]) {
      return absl::InvalidArgumentError(
          fmt::format("{}: a scene file needs 'name' and 'builder'", source_name));
    }
    SceneFileInfo f;
    f.name = n["name"].as<std::string>();
    f.builder = n["builder"].as<std::string>();
    f.description = n["description"] ? n["description"].as<std::string>() : "";
    f.source = yaml_text;
    files_[f.name] = f;
    return OkStatus();
  } catch (const YAML::Exception& e) {
    return absl::InvalidArgumentError(fmt::format("{}: {}", source_name, e.what()));
  }
}

std::vector<std::string> SceneLibrary::names() const {
  std::vector<std::string> out;
  for (const auto& [k, f] : files_) out.push_back(k);
  return out;
}

StatusOr<SceneFileInfo> SceneLibrary::info(const std::string& name) const {
  auto it = files_.find(name);
  if (it == files_.end()) {
    std::string known;
    for (const auto& [k, f] : files_) known += (known.empty() ? "" : ", ") + k;
    return absl::NotFoundError(
        fmt::format("sim/scenes: unknown scene '{}'; available scenes: {}", name, known));
  }
  return it->second;
}

StatusOr<ParamSet> SceneLibrary::parameters(const std::string& name) const {
  MVHSI_ASSIGN_OR_RETURN(const SceneFileInfo f, info(name));
  return paramsFor(rig_yaml_, f);
}

StatusOr<SceneSetup> SceneLibrary::load(const std::string& name,
                                        const std::map<std::string, std::string>& overrides) const {
  MVHSI_ASSIGN_OR_RETURN(const SceneFileInfo f, info(name));
  MVHSI_ASSIGN_OR_RETURN(ParamSet p, paramsFor(rig_yaml_, f));
  MVHSI_RETURN_IF_ERROR(p.setAll(overrides, "scene " + name));
  MVHSI_ASSIGN_OR_RETURN(RigConfig rc, rigConfigFromParams(p));
  const SceneBuilder* builder = findSceneBuilder(f.builder);
  if (!builder)
    return absl::InvalidArgumentError(
        fmt::format("sim/scenes/{}.yaml: unknown builder '{}'", name, f.builder));
  SceneSetup out;
  out.name = name;
  out.description = f.description;
  out.params = p;
  out.rig = std::make_shared<Rig>(rc);
  BuildContext b{out.params, out.rig->config(), *out.rig, &out};
  MVHSI_RETURN_IF_ERROR(builder->build(b));
  return out;
}

}  // namespace mvhsi::sim
