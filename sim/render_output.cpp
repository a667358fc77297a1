// SPDX-License-Identifier: Apache-2.0
#include "sim/render_output.h"

#include <chrono>
#include <cmath>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>

#include "core/base/atomic_file.h"
#include "core/base/sha256.h"
#include "core/io/tiff.h"
#include "mvhsi/version.h"
#include "sim/dslr_renderer.h"
#include "sim/spectral_renderer.h"

namespace mvhsi::sim {

namespace {

namespace fs = std::filesystem;

Status writeJson(const fs::path& path, const nlohmann::json& j) {
  std::error_code ec;
  fs::create_directories(path.parent_path(), ec);
  return writeFileAtomic(path, j.dump(2) + "\n");
}

std::string nowIso() {
  const auto now = std::chrono::system_clock::now();
  const std::time_t t = std::chrono::system_clock::to_time_t(now);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

// A quarter-size 8-bit PNG for people looking at the output (not part of the capture format).
void writePreview(const fs::path& path, const cv::Mat& img, double scale) {
  std::error_code ec;
  fs::create_directories(path.parent_path(), ec);
  cv::Mat small, out;
  cv::resize(img, small, cv::Size(), scale, scale, cv::INTER_AREA);
  if (small.depth() == CV_16U) {
    double mx = 0;
    cv::minMaxLoc(small.reshape(1), nullptr, &mx);
    small.convertTo(out, CV_8U, mx > 0 ? 255.0 / mx : 1.0);
  } else {
    out = small;
  }
  try {
    cv::imwrite(path.string(), out);
  } catch (const cv::Exception&) {
    // A preview is a convenience; failing to write one is not an error of the render.
  }
}

// Renders are deflate-compressed (level 4) in 16-row strips, float truth maps with the floating-point
// predictor: they are read back by the project's own code, so size matters more than reader coverage.
io::TiffWriteOptions renderTiff(io::TiffChannels channels) {
  io::TiffWriteOptions o;
  o.compression = io::TiffCompression::kDeflate;
  o.level = 4;
  o.predictor = io::TiffPredictor::kFloatingPoint;
  o.rows_per_strip = 16;
  o.channels = channels;
  o.software = "mvhsi sim";
  o.orientation_tag = false;
  return o;
}

struct Files {
  fs::path root;
  nlohmann::json list = nlohmann::json::array();
  Status add(const std::string& rel, const cv::Mat& img, io::TiffChannels channels, const std::string& role) {
    const fs::path p = root / rel;
    std::error_code ec;
    fs::create_directories(p.parent_path(), ec);
    MVHSI_RETURN_IF_ERROR(io::writeTiff(p, img, renderTiff(channels)));
    MVHSI_ASSIGN_OR_RETURN(const std::string sha, sha256File(p));
    list.push_back({{"path", rel}, {"sha256", sha}, {"bytes", fs::file_size(p)}, {"role", role}});
    return OkStatus();
  }
};

// One shot to write: a scene shot at one scene time (time-varying scenes give one job per time).
struct Job {
  size_t shot;
  double time_s;
  std::string label;
};

std::vector<Job> renderJobs(const SceneSetup& setup) {
  std::vector<Job> jobs;
  for (size_t i = 0; i < setup.shots.size(); ++i) {
    if (setup.time_varying) {
      for (double t : setup.times_s) jobs.push_back({i, t, fmt::format("t_{:06.1f}s", t)});
    } else {
      jobs.push_back({i, 0.0, setup.shots[i].label});
    }
  }
  return jobs;
}

StatusOr<std::vector<double>> parseWavelengths(const std::string& text) {
  std::vector<double> wavelengths;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    char* end = nullptr;
    const double v = std::strtod(item.c_str(), &end);
    if (item.empty() || end == item.c_str() || !(v >= 380 && v <= 780)) {
      return absl::InvalidArgumentError(
          fmt::format("spectral.wavelengths: '{}' is not a wavelength in 380–780 nm", item));
    }
    wavelengths.push_back(v);
  }
  return wavelengths;
}

// What every shot of one render shares.
struct RenderPlan {
  const SceneSetup& setup;
  const ParamSet& p;
  TruthLevel truth;
  bool spectral;
  std::vector<double> wavelengths;
  std::string mode;
};

DslrShotOptions dslrOptions(const RenderPlan& plan, const RenderOutputOptions& options, size_t job_index,
                            double time_s) {
  const ParamSet& p = plan.p;
  DslrShotOptions dopt;
  dopt.shutter_s = p.number("dslr.shutter_s");
  dopt.aperture_f = p.number("dslr.aperture_f");
  dopt.iso = p.integer("dslr.iso");
  dopt.sixteen_bit = p.text("dslr.output") == "linear16";
  dopt.truth = plan.truth != TruthLevel::None;
  dopt.seed = options.seed * 1000003ull + job_index;
  dopt.time_s = time_s;
  return dopt;
}

// The DSLR image, its raw mosaic and its truth maps.
Status addDslrFiles(const RenderPlan& plan, const DslrShot& ds, const fs::path& dir, Files* files) {
  MVHSI_RETURN_IF_ERROR(files->add("dslr/multiview.tiff", ds.image, io::TiffChannels::kColour, "dslr"));
  writePreview(dir / "preview/dslr.png", ds.image, 0.25);
  if (!ds.raw.empty())
    MVHSI_RETURN_IF_ERROR(files->add("dslr/multiview_raw.tiff", ds.raw, io::TiffChannels::kData, "dslr_raw"));
  if (plan.truth == TruthLevel::None) return OkStatus();
  MVHSI_RETURN_IF_ERROR(files->add("truth/dslr_view_id.tiff", ds.view_id, io::TiffChannels::kData, "truth"));
  MVHSI_RETURN_IF_ERROR(
      files->add("truth/dslr_object_id.tiff", ds.object_id, io::TiffChannels::kData, "truth"));
  if (plan.setup.spectral)
    MVHSI_RETURN_IF_ERROR(files->add("truth/dslr_sto2.tiff", ds.sto2, io::TiffChannels::kData, "truth"));
  if (plan.truth == TruthLevel::Full) {
    MVHSI_RETURN_IF_ERROR(files->add("truth/dslr_point.tiff", ds.point, io::TiffChannels::kData, "truth"));
    MVHSI_RETURN_IF_ERROR(files->add("truth/dslr_normal.tiff", ds.normal, io::TiffChannels::kData, "truth"));
  }
  return OkStatus();
}

nlohmann::json manifestHead(const SceneSetup& setup, const Job& job, const std::string& mode,
                            const DslrShotOptions& dopt, const DslrShot& ds) {
  nlohmann::json manifest;
  manifest["schema"] = "mvhsi.capture/1";
  manifest["capture_id"] = fmt::format("sim-{}-{}", setup.name, job.label);
  manifest["state"] = "complete";
  manifest["error"] = "";
  manifest["kind"] = "subject";
  manifest["subject_id"] = "simulated";
  manifest["session_id"] = setup.name;
  manifest["notes"] = setup.description;
  manifest["mode"] = mode;
  manifest["software"] = {{"name", "mvhsi sim"}, {"version", kVersion}, {"git", gitRevision()}};
  manifest["rig"] = {{"name", "simulated-rig"}, {"truth", "../rig_truth.json"}};
  manifest["scene"] = {{"name", setup.name}, {"time_s", job.time_s}};
  manifest["started_at"] = nowIso();
  manifest["dslr"] = {{"file", "dslr/multiview.tiff"}, {"iso", dopt.iso},
                      {"shutter_s", dopt.shutter_s},   {"aperture_f", dopt.aperture_f},
                      {"bit_depth", ds.bit_depth},     {"width", ds.image.cols},
                      {"height", ds.image.rows},       {"captured_at", nowIso()}};
  return manifest;
}

// One band's frame, white and dark reference; returns its manifest entry.
StatusOr<nlohmann::json> writeBand(const RenderPlan& plan, SpectralRenderer& sr, const Job& job,
                                   uint64_t seed, size_t bi, const fs::path& dir, Files* files) {
  const ParamSet& p = plan.p;
  const double nm = plan.wavelengths[bi];
  SpectralFrameRequest req;
  double fwhm = 0;
  if (plan.mode == "lctf") {
    req.illumination = SampledSpectrum::halogen(p.number("lamp.temperature_k"));
    fwhm = p.number("lctf.fwhm_nm");
    req.filter = FilterBand{nm, fwhm, lctfPeakTransmission(nm)};
  } else {
    fwhm = p.number("ol490.fwhm_nm");
    req.illumination = SampledSpectrum::band(nm, fwhm);
  }
  req.bit_depth = p.integer("spectral.bit_depth");
  req.binning = p.integer("spectral.binning");
  req.gain = p.number("spectral.gain");
  req.step_nm = p.number("spectral.step_nm");
  req.time_s = job.time_s;
  double exposure = p.number("spectral.exposure_s");
  if (exposure <= 0) exposure = std::max(1e-3, std::round(sr.autoExposure(req) * 1e3) / 1e3);
  req.exposure_s = exposure;
  const std::string tag = fmt::format("{:02d}_{:03.0f}nm", bi, nm);
  req.seed = seed * 31 + bi * 3;
  MVHSI_ASSIGN_OR_RETURN(const cv::Mat frame, sr.render(req));
  req.white_reference = true;
  req.seed += 1;
  MVHSI_ASSIGN_OR_RETURN(const cv::Mat white, sr.render(req));
  req.white_reference = false;
  req.illumination = SampledSpectrum{};
  req.seed += 1;
  MVHSI_ASSIGN_OR_RETURN(const cv::Mat dark, sr.render(req));
  const std::string band_file = "spectral/band_" + tag + ".tiff";
  const std::string white_file = "reference/white_" + tag + ".tiff";
  const std::string dark_file = "reference/dark_" + tag + ".tiff";
  MVHSI_RETURN_IF_ERROR(files->add(band_file, frame, io::TiffChannels::kData, "band"));
  writePreview(dir / fmt::format("preview/band_{}.png", tag), frame, 0.5);
  MVHSI_RETURN_IF_ERROR(files->add(white_file, white, io::TiffChannels::kData, "white"));
  MVHSI_RETURN_IF_ERROR(files->add(dark_file, dark, io::TiffChannels::kData, "dark"));
  return nlohmann::json{{"index", bi},
                        {"wavelength_nm", nm},
                        {"fwhm_nm", fwhm},
                        {"exposure_s", exposure},
                        {"gain", req.gain},
                        {"binning", req.binning},
                        {"bit_depth", req.bit_depth},
                        {"file", band_file},
                        {"captured_at", nowIso()},
                        {"sensor_temperature_c", -30.0},
                        {"white", white_file},
                        {"white_exposure_s", exposure},
                        {"dark", dark_file},
                        {"dark_exposure_s", exposure}};
}

Status addCcdTruthFiles(const SpectralTruth& st, Files* files) {
  MVHSI_RETURN_IF_ERROR(files->add("truth/ccd_sto2.tiff", st.sto2, io::TiffChannels::kData, "truth"));
  MVHSI_RETURN_IF_ERROR(files->add("truth/ccd_thb.tiff", st.thb, io::TiffChannels::kData, "truth"));
  MVHSI_RETURN_IF_ERROR(files->add("truth/ccd_scatter.tiff", st.scatter, io::TiffChannels::kData, "truth"));
  MVHSI_RETURN_IF_ERROR(files->add("truth/ccd_view_id.tiff", st.view_id, io::TiffChannels::kData, "truth"));
  MVHSI_RETURN_IF_ERROR(
      files->add("truth/ccd_object_id.tiff", st.object_id, io::TiffChannels::kData, "truth"));
  MVHSI_RETURN_IF_ERROR(files->add("truth/ccd_point.tiff", st.point, io::TiffChannels::kData, "truth"));
  MVHSI_RETURN_IF_ERROR(files->add("truth/ccd_normal.tiff", st.normal, io::TiffChannels::kData, "truth"));
  MVHSI_RETURN_IF_ERROR(files->add("truth/ccd_dslr_uv.tiff", st.dslr_uv, io::TiffChannels::kData, "truth"));
  return OkStatus();
}

// One capture directory: the DSLR shot, the spectral bands with their references, the truth and the
// manifest.
Status writeShot(const RenderPlan& plan, const RenderOutputOptions& options, const Job& job, size_t job_index,
                 DslrRenderer& dslr, const fs::path& dir) {
  const SceneSetup& setup = plan.setup;
  const ShotSpec& shot = setup.shots[job.shot];
  Files files{dir};
  const DslrShotOptions dopt = dslrOptions(plan, options, job_index, job.time_s);
  MVHSI_ASSIGN_OR_RETURN(DslrShot ds, dslr.render(*setup.rig, *shot.scene, dopt));
  MVHSI_RETURN_IF_ERROR(addDslrFiles(plan, ds, dir, &files));
  nlohmann::json manifest = manifestHead(setup, job, plan.mode, dopt, ds);
  nlohmann::json bands = nlohmann::json::array();
  if (plan.spectral && !plan.wavelengths.empty()) {
    SpectralRenderer sr(setup.rig, shot.scene);
    for (size_t bi = 0; bi < plan.wavelengths.size(); ++bi) {
      MVHSI_ASSIGN_OR_RETURN(nlohmann::json band, writeBand(plan, sr, job, dopt.seed, bi, dir, &files));
      bands.push_back(std::move(band));
    }
    if (plan.truth != TruthLevel::None) MVHSI_RETURN_IF_ERROR(addCcdTruthFiles(sr.truth(job.time_s), &files));
  }
  nlohmann::json shot_truth = shot.truth;
  shot_truth["label"] = job.label;
  shot_truth["time_s"] = job.time_s;
  if (setup.course) {
    shot_truth["roi_sto2"] = setup.course->sto2(job.time_s);
    shot_truth["roi_thb_uM"] = setup.course->thb(job.time_s);
  }
  MVHSI_RETURN_IF_ERROR(writeJson(dir / "truth/shot.json", shot_truth));
  manifest["bands"] = bands;
  manifest["references_from"] = "";
  manifest["files"] = files.list;
  manifest["finished_at"] = nowIso();
  return writeJson(dir / "manifest.json", manifest);
}

}  // namespace

Status writeSceneRender(const SceneSetup& setup, const RenderOutputOptions& options, const fs::path& out) {
  std::error_code ec;
  fs::create_directories(out, ec);
  if (ec)
    return absl::PermissionDeniedError(fmt::format("{}: cannot create ({})", out.string(), ec.message()));
  const ParamSet& p = setup.params;
  MVHSI_RETURN_IF_ERROR(writeJson(out / "rig_truth.json", rigTruthJson(*setup.rig)));
  const std::vector<Job> jobs = renderJobs(setup);
  TruthLevel truth = options.truth;
  if (truth == TruthLevel::Auto) truth = jobs.size() <= 4 ? TruthLevel::Full : TruthLevel::Compact;
  const bool spectral = options.spectral < 0 ? setup.spectral : options.spectral > 0;
  MVHSI_ASSIGN_OR_RETURN(std::vector<double> wavelengths, parseWavelengths(p.text("spectral.wavelengths")));
  const RenderPlan plan{setup, p, truth, spectral, std::move(wavelengths), p.text("spectral.mode")};

  nlohmann::json shots_json = nlohmann::json::array();
  DslrRenderer dslr;  // buffers kept across the shots of a series
  for (size_t ji = 0; ji < jobs.size(); ++ji) {
    const Job& job = jobs[ji];
    const fs::path dir = out / job.label;
    MVHSI_RETURN_IF_ERROR(writeShot(plan, options, job, ji, dslr, dir));
    shots_json.push_back({{"label", job.label}, {"dir", job.label}, {"time_s", job.time_s}});
    if (options.progress) options.progress(fmt::format("{}: wrote {}", setup.name, (dir).string()));
  }
  nlohmann::json scene;
  scene["scene"] = setup.name;
  scene["description"] = setup.description;
  scene["parameters"] = p.values();
  scene["truth"] = setup.truth;
  scene["shots"] = shots_json;
  scene["truth_level"] = truth == TruthLevel::Full      ? "full"
                         : truth == TruthLevel::Compact ? "compact"
                                                        : "none";
  scene["noise_seed"] = options.seed;
  return writeJson(out / "scene.json", scene);
}

}  // namespace mvhsi::sim
