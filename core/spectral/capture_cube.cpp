// SPDX-License-Identifier: Apache-2.0
#include "core/spectral/capture_cube.h"

#include <algorithm>
#include <map>

#include "core/base/sha256.h"
#include "core/capture/manifest.h"
#include "core/spectral/tiff_cube.h"

namespace mvhsi::spectral {
namespace {

namespace fs = std::filesystem;

StatusOr<cv::Mat> readFrame(const fs::path& path, const std::string& role, int band) {
  auto pages = io::readTiffPages(path);
  if (!pages.ok()) return annotate(pages.status(), fmt::format("{} frame of band {}", role, band));
  if (pages->size() != 1) {
    return absl::InvalidArgumentError(fmt::format("{}: {} frame of band {} has {} pages, expected one",
                                                  path.string(), role, band, pages->size()));
  }
  auto plane = bandPlane(pages->front(), path, 0);
  if (!plane.ok()) return annotate(plane.status(), fmt::format("{} frame of band {}", role, band));
  cv::Mat m = std::move(plane).value();
  if (m.depth() == CV_8U) m.convertTo(m, CV_16U);
  return m;
}

// The manifest's bands in index order, checked for what computing reflectance needs.
StatusOr<std::vector<capture::BandEntry>> spectralBands(const capture::Manifest& m,
                                                        const std::string& mname) {
  std::vector<capture::BandEntry> bands = m.bands;
  if (bands.empty())
    return absl::InvalidArgumentError(
        fmt::format("{}: capture {} has no spectral bands", mname, m.capture_id));
  for (size_t i = 0; i < bands.size(); ++i) {
    const capture::BandEntry& b = bands[i];
    const std::string where = fmt::format("{}: bands[{}]", mname, i);
    // A reference capture (white + dark only) has no sample frame; every other band must have one.
    if (b.file.empty() && m.kind != capture::CaptureKind::Reference)
      return absl::InvalidArgumentError(fmt::format("{}: missing 'file' (the band frame)", where));
    if (!(b.wavelength_nm > 0.0) || b.fwhm_nm < 0.0 || b.exposure_s < 0.0 || !(b.gain > 0.0)) {
      return absl::InvalidArgumentError(
          fmt::format("{}: invalid wavelength_nm {}, fwhm_nm {}, exposure_s {} or gain {}", where,
                      b.wavelength_nm, b.fwhm_nm, b.exposure_s, b.gain));
    }
    if (!(b.white_gain >= 0.0) || !(b.dark_gain >= 0.0)) {
      return absl::InvalidArgumentError(
          fmt::format("{}: invalid white_gain {} or dark_gain {} (must be > 0, or absent)", where,
                      b.white_gain, b.dark_gain));
    }
  }
  auto all_or_none = [&](auto has, const char* what) -> Status {
    const size_t n = size_t(std::count_if(bands.begin(), bands.end(), has));
    if (n != 0 && n != bands.size())
      return absl::InvalidArgumentError(
          fmt::format("{}: {} of {} bands list {}; all or none must", mname, n, bands.size(), what));
    return OkStatus();
  };
  MVHSI_RETURN_IF_ERROR(
      all_or_none([](const capture::BandEntry& b) { return !b.white.empty(); }, "a white reference"));
  MVHSI_RETURN_IF_ERROR(
      all_or_none([](const capture::BandEntry& b) { return !b.dark.empty(); }, "a dark frame"));
  std::stable_sort(bands.begin(), bands.end(), [](const capture::BandEntry& a, const capture::BandEntry& b) {
    return a.index < b.index;
  });
  return bands;
}

// One cube's frames and band metadata as they are read.
struct Frames {
  std::vector<cv::Mat> planes;
  std::vector<Band> bands;
};

Band bandOf(const capture::BandEntry& e) {
  Band b;
  b.wavelength_nm = e.wavelength_nm;
  b.fwhm_nm = e.fwhm_nm;
  b.exposure_s = e.exposure_s;
  b.gain = e.gain;
  return b;
}

// `what` names the frames in errors; a reference cube must match the sample's bands and size (`as`).
StatusOr<std::optional<SpectralCube>> makeCube(Frames frames, const CubeProvenance& prov,
                                               const SpectralCube* sample, const fs::path& dir,
                                               const char* what, const char* as = "") {
  if (frames.planes.empty()) return std::optional<SpectralCube>();
  auto cube = SpectralCube::create(std::move(frames.planes), std::move(frames.bands), prov);
  if (!cube.ok()) return annotate(cube.status(), fmt::format("{}: {}", dir.string(), what));
  if (sample && !sample->empty())
    MVHSI_RETURN_IF_ERROR(checkCompatible(*sample, *cube, fmt::format("{}: {}", dir.string(), as)));
  return std::optional<SpectralCube>(std::move(cube).value());
}

}  // namespace

StatusOr<CalibrationFrames> CaptureSpectral::calibrationFrames() const {
  if (!white) {
    return absl::FailedPreconditionError(
        fmt::format("capture {}: no white reference frames (manifest bands list no 'white' and no "
                    "'references_from'); take a "
                    "reference capture (white tile + dark) first or pass one explicitly",
                    capture_id));
  }
  CalibrationFrames f;
  f.white = *white;
  f.dark = dark;
  return f;
}

StatusOr<CaptureSpectral> readCaptureSpectral(const fs::path& dir, const CaptureReadOptions& options) {
  MVHSI_ASSIGN_OR_RETURN(const capture::Manifest m, capture::readManifest(dir));
  const std::string mname = (dir / capture::kManifestFile).string();
  CaptureSpectral out;
  out.dir = dir;
  out.capture_id = m.capture_id;
  out.kind = m.kind;
  out.mode = m.mode;
  out.state = m.state;
  if (options.require_complete && out.state != capture::CaptureState::Complete) {
    return absl::FailedPreconditionError(
        fmt::format("{}: capture state is '{}' ({}), not 'complete'", mname, toString(out.state), m.error));
  }
  if (m.dslr && !m.dslr->file.empty()) out.dslr_file = dir / m.dslr->file;
  MVHSI_ASSIGN_OR_RETURN(const std::vector<capture::BandEntry> entries, spectralBands(m, mname));

  const fs::path ref_dir = m.references_from.empty() ? dir : dir.parent_path() / m.references_from;
  if (!m.references_from.empty()) {
    out.notes.push_back(fmt::format("white/dark references taken from capture {}", m.references_from));
  }
  // Only this capture's own files are listed in its manifest; referenced frames belong to the other capture.
  auto read = [&](const std::string& rel, bool own, const char* role, int band) -> StatusOr<cv::Mat> {
    const fs::path full = (own ? dir : ref_dir) / rel;
    const capture::FileEntry* listed = m.file(rel);
    if (options.verify_checksums && own && listed) {
      MVHSI_ASSIGN_OR_RETURN(std::string sum, sha256File(full));
      if (sum != listed->sha256) {
        return absl::DataLossError(
            fmt::format("{}: SHA-256 {} differs from the manifest's {}: the file is corrupt", full.string(),
                        sum, listed->sha256));
      }
    }
    return readFrame(full, role, band);
  };

  Frames sample, whites, darks;
  int bit_depth = 0;
  for (const capture::BandEntry& e : entries) {
    if (!e.file.empty()) {
      MVHSI_ASSIGN_OR_RETURN(cv::Mat img, read(e.file, true, "sample", e.index));
      sample.planes.push_back(std::move(img));
      sample.bands.push_back(bandOf(e));
    }
    bit_depth = std::max(bit_depth, e.bit_depth);
    if (!e.white.empty()) {
      MVHSI_ASSIGN_OR_RETURN(cv::Mat w, read(e.white, m.references_from.empty(), "white", e.index));
      whites.planes.push_back(std::move(w));
      Band wb = bandOf(e);
      wb.exposure_s = e.whiteExposure();
      wb.gain = e.whiteGain();
      whites.bands.push_back(wb);
    }
    if (!e.dark.empty()) {
      MVHSI_ASSIGN_OR_RETURN(cv::Mat d, read(e.dark, m.references_from.empty(), "dark", e.index));
      darks.planes.push_back(std::move(d));
      Band db = bandOf(e);
      db.exposure_s = e.dark_exposure_s;
      db.gain = e.darkGain();
      darks.bands.push_back(db);
    }
  }
  CubeProvenance prov;
  prov.capture_id = out.capture_id;
  prov.source = dir.string();
  prov.mode = std::string(toString(out.mode));
  prov.bit_depth = bit_depth;
  if (!sample.planes.empty() && sample.planes.size() != entries.size()) {
    return absl::InvalidArgumentError(fmt::format("{}: {} of {} bands have a frame file; all or none must",
                                                  mname, sample.planes.size(), entries.size()));
  }
  MVHSI_ASSIGN_OR_RETURN(auto s, makeCube(std::move(sample), prov, nullptr, dir, "band frames"));
  if (s) out.sample = std::move(*s);
  MVHSI_ASSIGN_OR_RETURN(
      out.white, makeCube(std::move(whites), prov, &out.sample, dir, "white frames", "white reference"));
  MVHSI_ASSIGN_OR_RETURN(out.dark,
                         makeCube(std::move(darks), prov, &out.sample, dir, "dark frames", "dark frames"));
  return out;
}

}  // namespace mvhsi::spectral
