// SPDX-License-Identifier: Apache-2.0
#include "core/registration/registration.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>
#include <system_error>
#include <vector>

#include "core/base/atomic_file.h"
#include "core/base/json_integer.h"
#include "core/io/opencv_yaml.h"

namespace mvhsi::registration {

std::string_view modelName(TransformModel model) {
  switch (model) {
    case TransformModel::Homography:
      return "homography";
    case TransformModel::Affine:
      return "affine";
    case TransformModel::Similarity:
      return "similarity";
  }
  return "homography";
}

StatusOr<TransformModel> parseModel(std::string_view name) {
  if (name == "homography") return TransformModel::Homography;
  if (name == "affine") return TransformModel::Affine;
  if (name == "similarity") return TransformModel::Similarity;
  return absl::InvalidArgumentError(
      fmt::format("registration: unknown transform model '{}' (use homography, affine or similarity)",
                  std::string(name)));
}

cv::Point2d Registration::apply(const cv::Point2d& p) const {
  const cv::Vec3d q = moving_to_fixed * cv::Vec3d(p.x, p.y, 1.0);
  return {q[0] / q[2], q[1] / q[2]};
}

cv::Mat toGray8(const cv::Mat& image, double clahe_clip) {
  if (image.empty()) return {};
  cv::Mat f;
  image.convertTo(f, CV_32F);
  if (f.channels() == 3) cv::cvtColor(f, f, cv::COLOR_BGR2GRAY);
  if (f.channels() == 4) cv::cvtColor(f, f, cv::COLOR_BGRA2GRAY);
  std::vector<float> v;
  const size_t n = f.total(), step = std::max<size_t>(1, n / 65536);
  const float* p = f.ptr<float>();
  for (size_t i = 0; i < n; i += step) {
    if (std::isfinite(p[i])) v.push_back(p[i]);
  }
  cv::Mat out(f.size(), CV_8UC1, cv::Scalar(0));
  if (v.empty()) return out;
  std::sort(v.begin(), v.end());
  const float lo = v[static_cast<size_t>(0.005 * static_cast<double>(v.size() - 1))];
  const float hi = v[static_cast<size_t>(0.995 * static_cast<double>(v.size() - 1))];
  const float scale = hi > lo ? 255.0f / (hi - lo) : 0.0f;
  for (int y = 0; y < f.rows; ++y) {
    const float* s = f.ptr<float>(y);
    uint8_t* d = out.ptr<uint8_t>(y);
    for (int x = 0; x < f.cols; ++x) {
      d[x] = std::isfinite(s[x]) ? cv::saturate_cast<uint8_t>((s[x] - lo) * scale) : 0;
    }
  }
  if (clahe_clip > 0.0) {
    // Tiles of ~64 px: local enough to lift faint texture, large enough not to amplify noise.
    const int tiles = std::max(2, std::min(out.cols, out.rows) / 64);
    cv::createCLAHE(clahe_clip, cv::Size(tiles, tiles))->apply(out, out);
  }
  return out;
}

double featureScaleFor(cv::Size size, const RegistrationOptions& o) {
  constexpr double kHalveFromPixels = 1e6;
  if (o.feature_scale > 0.0) return o.feature_scale;
  return static_cast<double>(size.area()) >= kHalveFromPixels ? 0.5 : 1.0;
}

namespace {

// One image's SIFT features, positions and sizes in its own pixels.
struct Features {
  std::vector<cv::KeyPoint> keypoints;
  cv::Mat descriptors;
};

Features siftFeatures(const cv::Mat& gray, const RegistrationOptions& o) {
  const double scale = featureScaleFor(gray.size(), o);
  cv::Mat img = gray;
  if (scale != 1.0) cv::resize(gray, img, {}, scale, scale, cv::INTER_AREA);
  Features f;
  cv::SIFT::create(o.max_features, 3, o.sift_contrast_threshold)
      ->detectAndCompute(img, cv::noArray(), f.keypoints, f.descriptors);
  // resize samples at exactly 1/feature_scale even when it rounds an odd size (not at the size ratio); pixel
  // centres map as x = (x' + 0.5)·s − 0.5.
  const float s = static_cast<float>(1.0 / scale);
  for (cv::KeyPoint& k : f.keypoints) {
    k.pt = {(k.pt.x + 0.5f) * s - 0.5f, (k.pt.y + 0.5f) * s - 0.5f};
    k.size *= s;
  }
  return f;
}

int minimalSet(TransformModel m) {
  switch (m) {
    case TransformModel::Homography:
      return 4;
    case TransformModel::Affine:
      return 3;
    case TransformModel::Similarity:
      return 2;
  }
  return 4;
}

}  // namespace

StatusOr<Registration> registerImages(const cv::Mat& moving, const cv::Mat& fixed,
                                      const RegistrationOptions& o) {
  if (moving.empty() || fixed.empty()) {
    return absl::InvalidArgumentError("registration: empty image (CCD or DSLR centre view)");
  }
  if (o.min_inliers < minimalSet(o.model)) {
    return absl::InvalidArgumentError(
        fmt::format("registration: min_inliers {} is below the {} points a {} needs", o.min_inliers,
                    minimalSet(o.model), modelName(o.model)));
  }
  if (!(o.feature_scale >= 0.0 && o.feature_scale <= 1.0)) {
    return absl::InvalidArgumentError(fmt::format(
        "registration: feature_scale must be in (0, 1], or 0 for automatic, got {}", o.feature_scale));
  }
  Registration reg;
  reg.model = o.model;
  reg.source = "sift";
  reg.moving_size = moving.size();
  reg.fixed_size = fixed.size();
  const cv::Mat g1 = toGray8(moving, o.clahe_clip), g2 = toGray8(fixed, o.clahe_clip);
  Features f1, f2;
  const std::vector<cv::KeyPoint>&k1 = f1.keypoints, &k2 = f2.keypoints;
  std::vector<std::vector<cv::DMatch>> knn;
  try {
    f1 = siftFeatures(g1, o);
    f2 = siftFeatures(g2, o);
    reg.keypoints_moving = static_cast<int>(k1.size());
    reg.keypoints_fixed = static_cast<int>(k2.size());
    if (static_cast<int>(k1.size()) < o.min_inliers || static_cast<int>(k2.size()) < o.min_inliers) {
      return absl::FailedPreconditionError(
          fmt::format("registration: found {} SIFT features in the CCD image and {} in the centre view, need "
                      "≥ {} each (is "
                      "the scene textured and in focus, and the CCD image exposed?)",
                      k1.size(), k2.size(), o.min_inliers));
    }
    cv::FlannBasedMatcher matcher;
    matcher.knnMatch(f1.descriptors, f2.descriptors, knn, 2);
  } catch (const cv::Exception& e) {
    return absl::InternalError(fmt::format("registration: OpenCV SIFT/matching failed: {}", e.what()));
  }
  std::vector<cv::Point2f> src, dst;
  for (const auto& m : knn) {
    if (m.size() == 2 && m[0].distance < o.ratio * m[1].distance) {
      src.push_back(k1[static_cast<size_t>(m[0].queryIdx)].pt);
      dst.push_back(k2[static_cast<size_t>(m[0].trainIdx)].pt);
    }
  }
  reg.matches = static_cast<int>(src.size());
  if (reg.matches < o.min_inliers) {
    return absl::FailedPreconditionError(
        fmt::format("registration: {} of {} CCD features have an unambiguous match in the centre view (ratio "
                    "test {}), need "
                    "≥ {}: the images may not show the same scene",
                    reg.matches, k1.size(), o.ratio, o.min_inliers));
  }
  cv::Mat mask, T;
  try {
    switch (o.model) {
      case TransformModel::Homography:
        T = cv::findHomography(src, dst, cv::RANSAC, o.ransac_threshold_px, mask, 4000, 0.999);
        break;
      case TransformModel::Affine:
        T = cv::estimateAffine2D(src, dst, mask, cv::RANSAC, o.ransac_threshold_px, 4000, 0.999, 20);
        break;
      case TransformModel::Similarity:
        T = cv::estimateAffinePartial2D(src, dst, mask, cv::RANSAC, o.ransac_threshold_px, 4000, 0.999, 20);
        break;
    }
  } catch (const cv::Exception& e) {
    return absl::InternalError(fmt::format("registration: OpenCV transform fit failed: {}", e.what()));
  }
  if (T.empty()) {
    return absl::FailedPreconditionError(fmt::format(
        "registration: RANSAC found no consistent {} among {} matches", modelName(o.model), reg.matches));
  }
  cv::Matx33d H = cv::Matx33d::eye();
  for (int r = 0; r < T.rows; ++r) {
    for (int c = 0; c < 3; ++c) H(r, c) = T.at<double>(r, c);
  }
  reg.moving_to_fixed = H * (1.0 / H(2, 2));
  std::vector<double> err;
  for (size_t i = 0; i < src.size(); ++i) {
    if (!mask.at<uint8_t>(static_cast<int>(i))) continue;
    const cv::Point2d p = reg.apply(cv::Point2d(src[i].x, src[i].y));
    err.push_back(std::hypot(p.x - dst[i].x, p.y - dst[i].y));
  }
  reg.inliers = static_cast<int>(err.size());
  if (reg.inliers < o.min_inliers) {
    return absl::FailedPreconditionError(
        fmt::format("registration: {} RANSAC inliers (of {} matches) for the {}, need ≥ {}", reg.inliers,
                    reg.matches, modelName(o.model), o.min_inliers));
  }
  double s2 = 0.0;
  for (double e : err) s2 += e * e;
  reg.rms_px = std::sqrt(s2 / static_cast<double>(err.size()));
  std::sort(err.begin(), err.end());
  reg.median_px = err[err.size() / 2];
  reg.max_px = err.back();
  if (!(reg.rms_px <= o.max_rms_px)) {
    return absl::FailedPreconditionError(fmt::format(
        "registration: inlier RMS {:.2f} px exceeds {:.2f} px ({} inliers): the {} does not fit these images",
        reg.rms_px, o.max_rms_px, reg.inliers, modelName(o.model)));
  }
  const double det = cv::determinant(cv::Matx22d(H(0, 0), H(0, 1), H(1, 0), H(1, 1)));
  if (!(det > 0.0)) {
    return absl::FailedPreconditionError(
        "registration: the fitted transform mirrors the image (negative determinant); the match is wrong");
  }
  return reg;
}

Status saveRegistration(const std::filesystem::path& path, const Registration& r) {
  nlohmann::json H = nlohmann::json::array();
  for (int i = 0; i < 3; ++i)
    H.push_back({r.moving_to_fixed(i, 0), r.moving_to_fixed(i, 1), r.moving_to_fixed(i, 2)});
  const nlohmann::json j = {{"schema", "mvhsi.registration/1"},
                            {"moving_to_fixed", H},
                            {"model", std::string(modelName(r.model))},
                            {"source", r.source},
                            {"keypoints_moving", r.keypoints_moving},
                            {"keypoints_fixed", r.keypoints_fixed},
                            {"matches", r.matches},
                            {"inliers", r.inliers},
                            {"rms_px", r.rms_px},
                            {"median_px", r.median_px},
                            {"max_px", r.max_px},
                            {"moving_size", {r.moving_size.width, r.moving_size.height}},
                            {"fixed_size", {r.fixed_size.width, r.fixed_size.height}}};
  return writeFileAtomic(path, j.dump(2) + "\n");
}

namespace {

// A whole, non-negative number in an int, at most `max`.
StatusOr<int> wholeNumber(const nlohmann::json& v, const std::string& name, const std::filesystem::path& path,
                          int max = std::numeric_limits<int>::max()) {
  const bool fits = v.is_number() && integerFits<int>(v);
  const int i = fits ? v.get<int>() : -1;
  if (i < 0 || i > max)
    return absl::InvalidArgumentError(fmt::format("{}: '{}' must be a whole number from 0 to {}, got {}",
                                                  path.string(), name, max, v.dump()));
  return i;
}

StatusOr<int> countField(const nlohmann::json& j, const char* key, const std::filesystem::path& path) {
  if (!j.contains(key) || j[key].is_null()) return 0;
  return wholeNumber(j[key], key, path);
}

// [width, height] of an image the transform was estimated on, in pixels.
StatusOr<cv::Size> sizeField(const nlohmann::json& j, const char* key, const std::filesystem::path& path) {
  constexpr int kMaxSide = 1 << 16;
  if (!j.contains(key) || j[key].is_null()) return cv::Size();
  const nlohmann::json& v = j[key];
  if (!v.is_array() || v.size() != 2)
    return absl::InvalidArgumentError(
        fmt::format("{}: '{}' must be [width, height], got {}", path.string(), key, v.dump()));
  MVHSI_ASSIGN_OR_RETURN(const int w, wholeNumber(v[0], fmt::format("{}[0]", key), path, kMaxSide));
  MVHSI_ASSIGN_OR_RETURN(const int h, wholeNumber(v[1], fmt::format("{}[1]", key), path, kMaxSide));
  return cv::Size(w, h);
}

}  // namespace

StatusOr<Registration> loadRegistration(const std::filesystem::path& path) {
  MVHSI_ASSIGN_OR_RETURN(std::string text, readFile(path));
  Registration r;
  r.source = path.string();
  const auto first = text.find_first_not_of(" \t\r\n");
  if (first != std::string::npos && text[first] == '{') {
    try {
      const auto j = nlohmann::json::parse(text);
      if (j.value("schema", std::string()) != "mvhsi.registration/1") {
        return absl::InvalidArgumentError(fmt::format("{}: not an mvhsi.registration/1 file (schema '{}')",
                                                      path.string(), j.value("schema", "")));
      }
      const auto& H = j.at("moving_to_fixed");
      for (int i = 0; i < 3; ++i) {
        for (int c = 0; c < 3; ++c)
          r.moving_to_fixed(i, c) = H.at(static_cast<size_t>(i)).at(static_cast<size_t>(c)).get<double>();
      }
      auto model = parseModel(j.value("model", std::string("homography")));
      if (!model.ok()) return annotate(model.status(), path.string());
      r.model = *model;
      MVHSI_ASSIGN_OR_RETURN(r.inliers, countField(j, "inliers", path));
      MVHSI_ASSIGN_OR_RETURN(r.matches, countField(j, "matches", path));
      r.rms_px = j.value("rms_px", 0.0);
      r.median_px = j.value("median_px", 0.0);
      r.max_px = j.value("max_px", 0.0);
      MVHSI_ASSIGN_OR_RETURN(r.moving_size, sizeField(j, "moving_size", path));
      MVHSI_ASSIGN_OR_RETURN(r.fixed_size, sizeField(j, "fixed_size", path));
    } catch (const nlohmann::json::exception& e) {
      return absl::InvalidArgumentError(
          fmt::format("{}: malformed registration file ({})", path.string(), e.what()));
    }
  } else {
    MVHSI_RETURN_IF_ERROR(io::checkOpenCvYamlText(text, path.string(), "registration"));
    try {
      cv::FileStorage fs(text,
                         cv::FileStorage::READ | cv::FileStorage::MEMORY | cv::FileStorage::FORMAT_YAML);
      const cv::FileNode node = fs["ccd_to_centre_homography"];
      cv::Mat H;
      if (!node.empty()) node >> H;
      if (H.rows != 3 || H.cols != 3) {
        return absl::InvalidArgumentError(fmt::format(
            "{}: no 3×3 matrix 'ccd_to_centre_homography' (the CCD → centre-view transform) in this file",
            path.string()));
      }
      H.convertTo(H, CV_64F);
      for (int i = 0; i < 3; ++i) {
        for (int c = 0; c < 3; ++c) r.moving_to_fixed(i, c) = H.at<double>(i, c);
      }
    } catch (const cv::Exception& e) {
      return absl::InvalidArgumentError(
          fmt::format("{}: not a JSON or OpenCV YAML file ({})", path.string(), e.err));
    } catch (const std::exception& e) {  // OpenCV's parser lets some standard exceptions out, too
      return absl::InvalidArgumentError(
          fmt::format("{}: not a JSON or OpenCV YAML file ({})", path.string(), e.what()));
    }
  }
  if (!(std::abs(r.moving_to_fixed(2, 2)) > 0.0) || !std::isfinite(cv::norm(r.moving_to_fixed))) {
    return absl::InvalidArgumentError(fmt::format("{}: the stored transform is degenerate", path.string()));
  }
  r.moving_to_fixed *= 1.0 / r.moving_to_fixed(2, 2);
  return r;
}

cv::Mat warpToFixed(const cv::Mat& moving_map, const Registration& reg, cv::Size fixed_size,
                    uint8_t outside_value) {
  cv::Mat out;
  const cv::Mat H(reg.moving_to_fixed);
  if (moving_map.depth() == CV_8U) {
    cv::warpPerspective(moving_map, out, H, fixed_size, cv::INTER_NEAREST, cv::BORDER_CONSTANT,
                        cv::Scalar::all(outside_value));
  } else {
    cv::Mat f;
    moving_map.convertTo(f, CV_32F);
    cv::warpPerspective(f, out, H, fixed_size, cv::INTER_LINEAR, cv::BORDER_CONSTANT,
                        cv::Scalar::all(std::numeric_limits<double>::quiet_NaN()));
  }
  return out;
}

}  // namespace mvhsi::registration
