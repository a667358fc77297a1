// SPDX-License-Identifier: Apache-2.0
#include "core/calib/calibration_file.h"

#include <algorithm>
#include <ctime>
#include <random>

#include "core/base/atomic_file.h"
#include "core/base/sha256.h"
#include "core/io/opencv_yaml.h"
#include "mvhsi/version.h"

namespace mvhsi::calib {
namespace {

constexpr std::string_view kHashKey = "content_sha256:";

template <typename Fn>
Status guardCv(std::string_view where, Fn&& fn) {
  try {
    return fn();
  } catch (const cv::Exception& e) {
    return absl::DataLossError(fmt::format("{}: cannot parse calibration YAML ({})", where, e.err));
  } catch (const std::exception& e) {
    // OpenCV's parser also lets standard exceptions out (std::length_error for some corrupt files, found by
    // fuzzing: tests/fuzz/corpus/calibration/regress-*).
    return absl::DataLossError(fmt::format("{}: cannot parse calibration YAML ({})", where, e.what()));
  }
}

std::string matrixData(const cv::Mat& m) {
  std::string s;
  cv::Mat d;
  m.convertTo(d, CV_64F);
  for (int i = 0; i < static_cast<int>(d.total()); ++i)
    s += fmt::format("{}{:.17g}", i ? ", " : "", d.ptr<double>()[i]);
  return s;
}

}  // namespace

std::string isoUtc(Clock::WallTime t) {
  const std::time_t tt = std::chrono::system_clock::to_time_t(t);
  std::tm tm{};
  gmtime_r(&tt, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

CalibrationIdentity newCalibrationIdentity(const Clock& clock, std::string kind) {
  CalibrationIdentity id;
  const auto now = clock.wallNow();
  const std::time_t tt = std::chrono::system_clock::to_time_t(now);
  std::tm tm{};
  gmtime_r(&tt, &tm);
  char stamp[32];
  std::strftime(stamp, sizeof stamp, "%Y%m%dT%H%M%SZ", &tm);
  std::random_device rd;
  id.id = fmt::format("cal-{}-{:06x}", stamp, rd() & 0xffffffu);
  id.created_at = isoUtc(now);
  id.software = fmt::format("mvhsi {} ({})", kVersion, gitRevision());
  id.kind = std::move(kind);
  return id;
}

Status writeCalibrationFile(const std::filesystem::path& path, CalibrationIdentity* identity,
                            const std::function<void(cv::FileStorage&)>& body) {
  std::string text;
  Status s = guardCv(path.string(), [&]() -> Status {
    cv::FileStorage fs(".yml",
                       cv::FileStorage::WRITE | cv::FileStorage::MEMORY | cv::FileStorage::FORMAT_YAML);
    fs << "schema" << kCalibrationSchema;
    fs << "kind" << identity->kind;
    fs << "id" << identity->id;
    fs << "created_at" << identity->created_at;
    fs << "software" << identity->software;
    body(fs);
    text = fs.releaseAndGetString();
    return OkStatus();
  });
  MVHSI_RETURN_IF_ERROR(s);
  if (text.empty() || text.back() != '\n') text += '\n';
  identity->content_sha256 = sha256Hex(text);
  text += fmt::format("{} \"{}\"\n", kHashKey, identity->content_sha256);
  identity->verified = true;
  return writeFileAtomic(path, text);
}

StatusOr<CalibrationIdentity> readCalibrationFile(
    const std::filesystem::path& path, std::string_view kind, bool allow_foreign,
    const std::function<Status(const cv::FileNode& root)>& body) {
  const std::string where = path.string();
  MVHSI_ASSIGN_OR_RETURN(std::string text, readFile(path));
  CalibrationIdentity id;
  const size_t hash_pos = text.rfind(std::string("\n") + std::string(kHashKey));
  const bool has_schema = text.find(kCalibrationSchema) != std::string::npos;
  if (hash_pos != std::string::npos) {
    const std::string prefix = text.substr(0, hash_pos + 1);
    std::string stored = text.substr(hash_pos + 1 + kHashKey.size());
    stored.erase(0, stored.find_first_not_of(" \"'"));
    stored = stored.substr(0, stored.find_first_of("\"'\r\n "));
    const std::string actual = sha256Hex(prefix);
    if (stored != actual)
      return absl::DataLossError(fmt::format(
          "{}: calibration file is corrupt or was edited (content hash {} does not match the stored {}); "
          "recalibrate or restore the original file",
          where, actual.substr(0, 12), stored.substr(0, 12)));
    id.content_sha256 = actual;
    id.verified = true;
  } else if (has_schema || !allow_foreign) {
    return absl::DataLossError(fmt::format(
        "{}: calibration file has no content_sha256 line (truncated, or not written by mvhsi calibrate)",
        where));
  }
  MVHSI_RETURN_IF_ERROR(io::checkOpenCvYamlText(text, where, "calibration"));
  Status st = guardCv(where, [&]() -> Status {
    cv::FileStorage fs(text, cv::FileStorage::READ | cv::FileStorage::MEMORY | cv::FileStorage::FORMAT_YAML);
    if (!fs.isOpened())
      return absl::DataLossError(fmt::format("{}: not a readable YAML/XML calibration file", where));
    const cv::FileNode root = fs.root();
    if (id.verified) {
      std::string schema;
      root["schema"] >> schema;
      if (schema != kCalibrationSchema)
        return absl::InvalidArgumentError(fmt::format("{}: unsupported calibration schema '{}' (expected {})",
                                                      where, schema, kCalibrationSchema));
      root["kind"] >> id.kind;
      root["id"] >> id.id;
      root["created_at"] >> id.created_at;
      root["software"] >> id.software;
      if (!kind.empty() && id.kind != kind)
        return absl::InvalidArgumentError(
            fmt::format("{}: is a '{}' calibration, expected '{}'", where, id.kind, kind));
    }
    return annotate(body(root), where);
  });
  MVHSI_RETURN_IF_ERROR(st);
  return id;
}

Status readMatrix(const cv::FileNode& node, std::string_view what, cv::Mat* out) {
  *out = cv::Mat();
  if (node.empty() || node.isNone()) return OkStatus();
  if (node.isMap()) {
    const cv::FileNode rows = node["rows"], cols = node["cols"], data = node["data"];
    if (!rows.isInt() || !cols.isInt())
      return absl::InvalidArgumentError(fmt::format("{}: matrix rows/cols are not integers", what));
    const int64_t r = static_cast<int>(rows), c = static_cast<int>(cols);
    const int64_t n = data.isSeq() ? static_cast<int64_t>(data.size()) : (data.empty() ? 0 : 1);
    if (r < 0 || c < 0 || r * c > n)
      return absl::InvalidArgumentError(fmt::format("{}: matrix of {}×{} has only {} values", what, r, c, n));
  }
  node >> *out;
  return OkStatus();
}

void writeCameraModel(cv::FileStorage& fs, const CameraModel& camera) {
  fs << "image_width" << camera.image_size.width;
  fs << "image_height" << camera.image_size.height;
  fs << "camera_matrix" << cv::Mat(camera.K);
  fs << "distortion_coefficients" << camera.distMat();
}

StatusOr<CameraModel> readCameraModel(const cv::FileNode& node, std::string_view where) {
  CameraModel c;
  cv::Mat K, dist;
  MVHSI_RETURN_IF_ERROR(readMatrix(node["camera_matrix"], fmt::format("{}: camera_matrix", where), &K));
  MVHSI_RETURN_IF_ERROR(
      readMatrix(node["distortion_coefficients"], fmt::format("{}: distortion_coefficients", where), &dist));
  node["image_width"] >> c.image_size.width;
  node["image_height"] >> c.image_size.height;
  if (K.rows != 3 || K.cols != 3)
    return absl::InvalidArgumentError(fmt::format("{}: camera_matrix missing or not 3×3", where));
  if (dist.total() != 4 && dist.total() != 5 && dist.total() != 8 && dist.total() != 14)
    return absl::InvalidArgumentError(
        fmt::format("{}: distortion_coefficients missing or of odd length", where));
  K.convertTo(K, CV_64F);
  dist.convertTo(dist, CV_64F);
  c.K = cv::Matx33d(K);
  for (int k = 0; k < 5; ++k) c.dist[k] = k < static_cast<int>(dist.total()) ? dist.ptr<double>()[k] : 0.0;
  for (int k = 5; k < static_cast<int>(dist.total()); ++k)
    if (dist.ptr<double>()[k] != 0.0)
      return absl::InvalidArgumentError(fmt::format(
          "{}: rational/thin-prism distortion terms are not supported (only k1,k2,p1,p2,k3)", where));
  if (!(c.fx() > 0) || !(c.fy() > 0) || c.K(2, 2) != 1.0 || c.K(1, 0) != 0 || c.K(2, 0) != 0 ||
      c.K(2, 1) != 0)
    return absl::InvalidArgumentError(
        fmt::format("{}: camera_matrix is not a valid intrinsic matrix", where));
  if (c.image_size.width <= 0 || c.image_size.height <= 0)
    return absl::InvalidArgumentError(fmt::format("{}: image_width/image_height missing", where));
  // Readers allocate and trace images of this size (the rig's view layout): a corrupt size must be an error,
  // not a terabyte allocation or an hour of ray tracing.
  if (c.image_size.width > kMaxCalibrationImageSide || c.image_size.height > kMaxCalibrationImageSide)
    return absl::InvalidArgumentError(fmt::format("{}: image size {}×{} is beyond {} pixels a side", where,
                                                  c.image_size.width, c.image_size.height,
                                                  kMaxCalibrationImageSide));
  return c;
}

Status writeCameraCalibration(const std::filesystem::path& path, const MonoCalibration& cal,
                              CalibrationIdentity* identity) {
  return writeCalibrationFile(path, identity, [&](cv::FileStorage& fs) {
    fs << "board"
       << "{"
       << "cols" << cal.board.cols << "rows" << cal.board.rows << "square_mm" << cal.board.square_mm << "}";
    writeCameraModel(fs, cal.camera);
    fs << "rms_px" << cal.rms_px;
    fs << "views"
       << "[";
    for (const auto& v : cal.views) {
      const CornerSet* set = nullptr;
      for (const auto& c : cal.corner_sets)
        if (c.name == v.name) set = &c;
      fs << "{"
         << "name" << v.name << "used" << static_cast<int>(v.used);
      if (v.used) {
        fs << "rms_px" << v.rms_px << "corners" << v.corners << "rvec" << cv::Mat(v.rvec) << "tvec_mm"
           << cv::Mat(v.tvec);
        if (set) {
          // Corner pixels and board points, so the lens can be refined together with a rig calibration later.
          fs << "image_points" << cv::Mat(set->image).reshape(1) << "object_points"
             << cv::Mat(set->object).reshape(1);
        }
      } else {
        fs << "reason" << v.reason;
      }
      fs << "}";
    }
    fs << "]";
  });
}

StatusOr<CameraCalibrationFile> readCameraCalibration(const std::filesystem::path& path) {
  CameraCalibrationFile out;
  auto id = readCalibrationFile(path, "camera", true, [&](const cv::FileNode& root) -> Status {
    MVHSI_ASSIGN_OR_RETURN(out.camera, readCameraModel(root, "camera"));
    if (!root["rms_px"].empty())
      root["rms_px"] >> out.rms_px;
    else if (!root["avg_reprojection_error"].empty())
      root["avg_reprojection_error"] >> out.rms_px;
    const cv::FileNode views = root["views"];
    if (views.isSeq())
      for (const auto& v : views) {
        cv::Mat img, obj;
        MVHSI_RETURN_IF_ERROR(readMatrix(v["image_points"], "views: image_points", &img));
        MVHSI_RETURN_IF_ERROR(readMatrix(v["object_points"], "views: object_points", &obj));
        if (img.empty() || obj.empty()) continue;
        if (img.cols != 2 || obj.cols != 3 || img.rows != obj.rows)
          return absl::InvalidArgumentError("views: image_points/object_points have inconsistent shapes");
        CornerSet c;
        v["name"] >> c.name;
        img.convertTo(img, CV_32F);
        obj.convertTo(obj, CV_32F);
        for (int r = 0; r < img.rows; ++r) {
          c.image.emplace_back(img.at<float>(r, 0), img.at<float>(r, 1));
          c.object.emplace_back(obj.at<float>(r, 0), obj.at<float>(r, 1), obj.at<float>(r, 2));
        }
        out.corner_sets.push_back(std::move(c));
      }
    return OkStatus();
  });
  if (!id.ok()) return id.status();
  out.identity = *id;
  return out;
}

Status writeRosCameraInfo(const std::filesystem::path& path, std::string_view camera_name,
                          const CameraModel& camera, const cv::Matx33d& R, const cv::Matx34d* P) {
  cv::Matx34d proj;
  if (P) {
    proj = *P;
  } else {
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) proj(r, c) = camera.K(r, c);
  }
  std::string y;
  y += fmt::format("image_width: {}\nimage_height: {}\ncamera_name: {}\n", camera.image_size.width,
                   camera.image_size.height, camera_name);
  y += fmt::format("camera_matrix:\n  rows: 3\n  cols: 3\n  data: [{}]\n", matrixData(cv::Mat(camera.K)));
  y += "distortion_model: plumb_bob\n";
  y += fmt::format("distortion_coefficients:\n  rows: 1\n  cols: 5\n  data: [{}]\n",
                   matrixData(camera.distMat()));
  y += fmt::format("rectification_matrix:\n  rows: 3\n  cols: 3\n  data: [{}]\n", matrixData(cv::Mat(R)));
  y += fmt::format("projection_matrix:\n  rows: 3\n  cols: 4\n  data: [{}]\n", matrixData(cv::Mat(proj)));
  return writeFileAtomic(path, y);
}

}  // namespace mvhsi::calib
