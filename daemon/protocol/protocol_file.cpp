// SPDX-License-Identifier: Apache-2.0
// parseProtocol: YAML → Protocol, every key checked, every error "file:line: key …" (docs/protocols.md).
#include <yaml-cpp/yaml.h>

#include <cmath>
#include <regex>

#include "core/base/sha256.h"
#include "daemon/protocol/protocol.h"
#include "drivers/rig/param_reader.h"

namespace mvhsi::daemon::protocol {

using drivers::ParamReader;

std::string_view toString(Content content) { return content == Content::Full ? "full" : "cube"; }
std::string_view toString(StageKind kind) { return kind == StageKind::Subject ? "subject" : "reference"; }

std::string_view toString(SuspenderKind kind) {
  switch (kind) {
    case SuspenderKind::DeviceLost:
      return "device_lost";
    case SuspenderKind::AmbientLight:
      return "ambient_light";
    case SuspenderKind::Motion:
      return "motion";
  }
  return "?";
}

std::optional<SuspenderKind> parseSuspenderKind(std::string_view text) {
  for (SuspenderKind k : {SuspenderKind::DeviceLost, SuspenderKind::AmbientLight, SuspenderKind::Motion})
    if (text == toString(k)) return k;
  return std::nullopt;
}

int plannedCount(double duration_s, double cadence_s) {
  if (!(duration_s > 0) || !(cadence_s > 0)) return 0;
  return int(std::ceil(duration_s / cadence_s - 1e-9));
}

int Protocol::plannedCaptures() const {
  int n = 0;
  for (const Stage& s : stages) {
    if (s.count)
      n += *s.count;
    else if (s.cadence_s)
      n += plannedCount(*s.duration_s, *s.cadence_s);
  }
  return n;
}

double Protocol::plannedDurationS() const {
  double t = 0;
  for (const Stage& s : stages) {
    if (s.duration_s)
      t += *s.duration_s;
    else if (s.cadence_s && s.count)
      t += (*s.count - 1) * *s.cadence_s;
  }
  return t;
}

const Stage* Protocol::stage(std::string_view name) const {
  for (const Stage& s : stages)
    if (s.name == name) return &s;
  return nullptr;
}

namespace {

const std::regex kNamePattern("[A-Za-z0-9][A-Za-z0-9_.-]{0,63}");

// The first error anywhere in the file. Nested readers report their own "file:line: key …" message; the
// parent only marks the key as read.
struct Errors {
  Status first;
  void keep(const Status& st) {
    if (first.ok() && !st.ok()) first = st;
  }
  bool ok() const { return first.ok(); }
};

std::string describe(const YAML::Node& n) {
  if (n.IsScalar()) return "'" + n.Scalar() + "'";
  if (n.IsSequence()) return "a list";
  if (n.IsMap()) return "a mapping";
  return "nothing";
}

// A list of numbers in [lo, hi] under `key` (a single number too when `scalar_ok`).
std::vector<double> numbers(ParamReader& p, const std::string& key, double lo, double hi, bool scalar_ok) {
  const YAML::Node n = p.raw(key);
  std::vector<double> out;
  if (!n || n.IsNull()) return out;
  std::vector<YAML::Node> items;
  if (n.IsSequence() && n.size() > 0) {
    for (const auto& e : n) items.push_back(e);
  } else if (scalar_ok && n.IsScalar()) {
    items.push_back(n);
  } else {
    p.fail(key, fmt::format("must be {}a non-empty list of numbers, got {}", scalar_ok ? "a number or " : "",
                            describe(n)));
    return {};
  }
  for (const auto& e : items) {
    double v = 0;
    try {
      if (!e.IsScalar()) throw YAML::Exception(e.Mark(), "not a scalar");
      v = e.as<double>();
    } catch (const YAML::Exception&) {
      p.fail(key, fmt::format("must hold numbers only, got {}", describe(e)));
      return {};
    }
    if (!std::isfinite(v) || v < lo || v > hi) {
      p.fail(key, fmt::format("values must lie in [{}, {}], got {}", lo, hi, e.Scalar()));
      return {};
    }
    out.push_back(v);
  }
  return out;
}

std::string requiredName(ParamReader& p, const std::string& key) {
  if (!p.has(key)) p.fail(key, "is required");
  std::string name = p.text(key, "");
  if (p.status().ok() && !std::regex_match(name, kNamePattern))
    p.fail(key, fmt::format("must be 1–64 letters, digits, '_', '-' or '.', starting with a letter or digit, "
                            "got '{}'",
                            name));
  return name;
}

std::optional<SceneSetup> readScene(ParamReader& parent, const std::string& key, Errors& errors) {
  ParamReader p = parent.child(key);
  if (!parent.has(key)) return std::nullopt;
  SceneSetup s;
  if (!p.has("scene")) p.fail("scene", "is required (a scene of `mvhsictl scenes`)");
  s.scene = p.text("scene", "");
  s.params = p.textMap("params");
  errors.keep(p.finish());
  return s;
}

CaptureSpec readCapture(ParamReader& parent, const std::string& key, const CaptureSpec& defaults,
                        Errors& errors) {
  CaptureSpec c = defaults;
  ParamReader p = parent.child(key);
  if (!parent.has(key)) return c;
  if (p.has("wavelengths_nm")) c.wavelengths_nm = numbers(p, "wavelengths_nm", 200, 2500, false);
  if (p.has("exposure_s")) c.exposures_s = numbers(p, "exposure_s", 1e-6, 3600, true);
  const std::string mode = p.text("mode", "", {"lctf", "ol490"});
  if (!mode.empty()) c.mode = mode == "ol490" ? SpectralMode::Ol490 : SpectralMode::Lctf;
  const std::string content = p.text("content", "", {"full", "cube"});
  if (!content.empty()) c.content = content == "cube" ? Content::Cube : Content::Full;
  if (p.status().ok() && !c.wavelengths_nm.empty() && c.exposures_s.size() > 1 &&
      c.exposures_s.size() != c.wavelengths_nm.size())
    p.fail("exposure_s", fmt::format("has {} values for {} wavelengths: give one value or one per wavelength",
                                     c.exposures_s.size(), c.wavelengths_nm.size()));
  errors.keep(p.finish());
  return c;
}

// The stage's suspenders: a list of names, each configured under the protocol's suspenders:.
std::set<SuspenderKind> readStageSuspenders(ParamReader& p, const std::set<SuspenderKind>& configured) {
  if (!p.has("suspenders")) return configured;
  const YAML::Node n = p.raw("suspenders");
  std::set<SuspenderKind> out;
  if (!n.IsSequence()) {
    p.fail("suspenders",
           fmt::format("must be a list of suspender names (device_lost, ambient_light, motion), "
                       "got {}",
                       describe(n)));
    return out;
  }
  for (const auto& e : n) {
    const auto k = e.IsScalar() ? parseSuspenderKind(e.Scalar()) : std::nullopt;
    if (!k) {
      p.fail("suspenders",
             fmt::format("unknown suspender {} (device_lost, ambient_light, motion)", describe(e)));
      return out;
    }
    if (!configured.count(*k)) {
      p.fail("suspenders",
             fmt::format("'{}' is not configured under the protocol's suspenders:", toString(*k)));
      return out;
    }
    out.insert(*k);
  }
  return out;
}

// Exactly one length and, for subject stages, exactly one cadence.
void checkStageTiming(ParamReader& p, Stage& s, bool fastest, bool has_capture) {
  if (s.kind == StageKind::Reference) {
    const char* extra = s.duration_s  ? "duration_s"
                        : s.cadence_s ? "cadence_s"
                        : fastest     ? "cadence"
                        : has_capture ? "capture"
                                      : nullptr;
    if (extra)
      p.fail(extra,
             "does not apply to a reference stage (one white + dark capture with the wavelengths of "
             "the stage after it)");
    else if (s.count && *s.count != 1)
      p.fail("count", fmt::format("of a reference stage must be 1, got {}", *s.count));
    s.count = 1;
    return;
  }
  if (s.duration_s.has_value() == s.count.has_value())
    p.fail(s.duration_s ? "count" : "duration_s",
           "give exactly one of duration_s (a timed stage) and count (a number of captures)");
  else if (s.cadence_s.has_value() == fastest)
    p.fail(fastest ? "cadence_s" : "cadence",
           "give exactly one of cadence_s (a capture every N s) and cadence: fastest (as fast as the rig "
           "allows)");
}

Stage readStage(const YAML::Node& node, const std::string& file, int index, const CaptureSpec& defaults,
                const std::set<SuspenderKind>& configured, Errors& errors) {
  Stage s;
  s.line = node.Mark().line + 1;
  ParamReader p(node, file, fmt::format("stages[{}]", index));
  s.name = requiredName(p, "name");
  s.kind = p.text("kind", "subject", {"subject", "reference"}) == "reference" ? StageKind::Reference
                                                                              : StageKind::Subject;
  const bool has_duration = p.has("duration_s"), has_count = p.has("count"), has_cadence = p.has("cadence_s");
  const double duration = p.number("duration_s", 0, 1e-3, 7 * 24 * 3600.0);
  const int64_t count = p.integer("count", 1, 1, 100000);
  const double cadence = p.number("cadence_s", 1, 1e-3, 24 * 3600.0);
  if (has_duration) s.duration_s = duration;
  if (has_count) s.count = int(count);
  if (has_cadence) s.cadence_s = cadence;
  const bool fastest = p.text("cadence", "", {"fastest"}) == "fastest";
  const bool has_capture = p.has("capture");
  s.capture = readCapture(p, "capture", defaults, errors);
  s.prompt = p.text("prompt", "");
  s.resumable = p.flag("resumable", true);
  s.suspenders = readStageSuspenders(p, configured);
  s.simulation = readScene(p, "simulation", errors);
  if (p.status().ok() && errors.ok()) checkStageTiming(p, s, fastest, has_capture);
  errors.keep(p.finish());
  return s;
}

void readSuspenderSettings(ParamReader& top, SuspenderSettings& s, std::set<SuspenderKind>& configured,
                           Errors& errors) {
  ParamReader p = top.child("suspenders");
  if (!top.has("suspenders")) {
    configured = {SuspenderKind::DeviceLost};  // a lost device is waited for unless a protocol says otherwise
    return;
  }
  if (p.has("device_lost")) configured.insert(SuspenderKind::DeviceLost);
  ParamReader d = p.child("device_lost");
  s.device_lost.check_interval_s = d.number("check_interval_s", s.device_lost.check_interval_s, 0.01, 3600);
  errors.keep(d.finish());

  if (p.has("ambient_light")) configured.insert(SuspenderKind::AmbientLight);
  ParamReader a = p.child("ambient_light");
  AmbientLightSettings& av = s.ambient_light;
  av.trip_dn = a.number("trip_dn", av.trip_dn, 0, 1e6);
  av.resume_dn = a.number("resume_dn", av.resume_dn, 0, 1e6);
  av.exposure_s = a.number("exposure_s", av.exposure_s, 1e-5, 60);
  av.check_interval_s = a.number("check_interval_s", av.check_interval_s, 0.01, 3600);
  if (a.status().ok() && !(av.resume_dn < av.trip_dn))
    a.fail("resume_dn", fmt::format("must be below trip_dn ({}), got {}", av.trip_dn, av.resume_dn));
  errors.keep(a.finish());

  if (p.has("motion")) configured.insert(SuspenderKind::Motion);
  ParamReader m = p.child("motion");
  MotionSettings& mv = s.motion;
  mv.trip_px = m.number("trip_px", mv.trip_px, 0.01, 1e4);
  mv.resume_px = m.number("resume_px", mv.resume_px, 0, 1e4);
  mv.settle_count = int(m.integer("settle_count", mv.settle_count, 1, 100));
  mv.wavelength_nm = m.number("wavelength_nm", mv.wavelength_nm, 0, 2500);
  mv.exposure_s = m.number("exposure_s", mv.exposure_s, 0, 60);
  mv.check_interval_s = m.number("check_interval_s", mv.check_interval_s, 0.01, 3600);
  if (m.status().ok() && !(mv.resume_px < mv.trip_px))
    m.fail("resume_px", fmt::format("must be below trip_px ({}), got {}", mv.trip_px, mv.resume_px));
  errors.keep(m.finish());
  errors.keep(p.finish());
}

Roi readRoi(const YAML::Node& node, const std::string& file, size_t index, std::set<std::string>& names,
            Errors& errors) {
  ParamReader p(node, file, fmt::format("rois[{}]", index));
  Roi r;
  r.name = requiredName(p, "name");
  r.frame = p.text("frame", r.frame, {"centre_view", "ccd"});
  const YAML::Node poly = p.raw("polygon");
  if (!poly || !poly.IsSequence() || poly.size() < 3) {
    p.fail("polygon", "must be a list of at least 3 [x, y] points (pixels)");
  } else {
    for (const auto& pt : poly) {
      try {
        if (!pt.IsSequence() || pt.size() != 2) throw YAML::Exception(pt.Mark(), "not a pair");
        r.polygon.emplace_back(pt[0].as<double>(), pt[1].as<double>());
      } catch (const YAML::Exception&) {
        p.fail("polygon", fmt::format("points must be [x, y] pairs of numbers, got {}", describe(pt)));
        break;
      }
    }
  }
  if (p.status().ok() && !names.insert(r.name).second)
    p.fail("name", fmt::format("'{}' is used twice (\"valid\", the whole valid region, and \"tissue\", the "
                               "tissue mask, are always reported)",
                               r.name));
  errors.keep(p.finish());
  return r;
}

std::vector<Roi> readRois(ParamReader& top, Errors& errors) {
  std::vector<Roi> rois;
  const YAML::Node n = top.raw("rois");
  if (!n || n.IsNull()) return rois;
  if (!n.IsSequence()) {
    top.fail("rois", fmt::format("must be a list of regions, got {}", describe(n)));
    return rois;
  }
  std::set<std::string> names = {"valid", "tissue"};
  for (size_t i = 0; i < n.size() && errors.ok(); ++i)
    rois.push_back(readRoi(n[i], top.file(), i, names, errors));
  return rois;
}

void readStages(ParamReader& top, Protocol& pr, const CaptureSpec& defaults,
                const std::set<SuspenderKind>& configured, Errors& errors) {
  const YAML::Node stages = top.raw("stages");
  if (!stages || !stages.IsSequence() || stages.size() == 0) {
    top.fail("stages", "is required: a list of at least one stage");
    return;
  }
  std::set<std::string> names;
  for (size_t i = 0; i < stages.size() && errors.ok(); ++i) {
    Stage s = readStage(stages[i], pr.file, int(i), defaults, configured, errors);
    if (!errors.ok()) return;
    if (!names.insert(s.name).second) {
      errors.keep(absl::InvalidArgumentError(fmt::format(
          "{}:{}: stages[{}].name '{}' is used by an earlier stage", pr.file, s.line, i, s.name)));
      return;
    }
    pr.stages.push_back(std::move(s));
  }
  const Stage& last = pr.stages.back();
  if (last.kind == StageKind::Reference)
    errors.keep(absl::InvalidArgumentError(
        fmt::format("{}:{}: stages[{}] is a reference stage, but no subject stage follows it to use it",
                    pr.file, last.line, pr.stages.size() - 1)));
}

}  // namespace

StatusOr<Protocol> parseProtocol(const std::string& text, const std::string& file) {
  std::optional<YAML::Node> root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    return absl::InvalidArgumentError(
        fmt::format("{}:{}:{}: YAML syntax error: {}", file, e.mark.line + 1, e.mark.column + 1, e.msg));
  }
  if (!root->IsMap())
    return absl::InvalidArgumentError(
        fmt::format("{}: a protocol is a mapping (schema:, name:, stages:, …)", file));
  Protocol pr;
  pr.source = text;
  pr.file = file;
  pr.sha256 = sha256Hex(text);
  Errors errors;
  ParamReader top(*root, file, "");
  if (!top.has("schema")) top.fail("schema", fmt::format("is required: schema: {}", kProtocolSchema));
  pr.schema = top.text("schema", kProtocolSchema);
  if (top.status().ok() && pr.schema != kProtocolSchema)
    top.fail("schema",
             fmt::format("'{}' is not a schema this daemon reads (it reads {})", pr.schema, kProtocolSchema));
  pr.name = requiredName(top, "name");
  pr.title = top.text("title", pr.name);
  pr.description = top.text("description", "");
  errors.keep(top.status());
  std::set<SuspenderKind> configured;
  readSuspenderSettings(top, pr.suspenders, configured, errors);
  pr.rois = readRois(top, errors);
  pr.simulation = readScene(top, "simulation", errors);
  const CaptureSpec defaults = readCapture(top, "defaults", CaptureSpec{}, errors);
  if (errors.ok()) readStages(top, pr, defaults, configured, errors);
  errors.keep(top.finish());
  if (!errors.ok()) return errors.first;
  return pr;
}

}  // namespace mvhsi::daemon::protocol
