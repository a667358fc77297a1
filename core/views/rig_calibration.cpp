// SPDX-License-Identifier: Apache-2.0
// calibrateRig's passes over the shots: the detectors on every view, boards cut by the view edge labelled
// from the start geometry, a second look with the other views masked once the layout is known, and single
// corners predicted and refined locally; each followed by the joint adjustment (rig_problem.h).
#include "core/views/rig_calibration.h"

#include <algorithm>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/utility.hpp>

#include "core/views/rig_problem.h"

namespace mvhsi::views {
namespace {

using calib::BoardSpec;
using calib::CameraModel;
using detail::RigProblem;

Status checkShots(const std::vector<calib::CalibrationImage>& shots, const RigCalibrationOptions& options) {
  if (shots.empty()) return absl::InvalidArgumentError("rig calibration: no images given");
  const cv::Size size = shots[0].image.size();
  for (const auto& s : shots) {
    if (s.image.empty())
      return absl::InvalidArgumentError(fmt::format("{}: image is empty or unreadable", s.name));
    if (s.image.size() != size)
      return absl::InvalidArgumentError(fmt::format("{}: image is {}×{} but {} is {}×{}", s.name,
                                                    s.image.cols, s.image.rows, shots[0].name, size.width,
                                                    size.height));
  }
  if (options.camera && options.camera->image_size != size)
    return absl::InvalidArgumentError(fmt::format(
        "the camera calibration is for {}×{} images but the shots are {}×{}",
        options.camera->image_size.width, options.camera->image_size.height, size.width, size.height));
  return OkStatus();
}

// The partial-board search on one view (smaller search image than the whole-board detector's).
std::optional<calib::PartialGrid> findPartialBoard(const cv::Mat& grey, const BoardSpec& board,
                                                   const calib::DetectOptions& detect) {
  calib::DetectOptions po = detect;
  po.max_search_side_px = std::min(po.max_search_side_px, 800);
  return calib::detectPartialChessboard(grey, board, 3, 3, po);
}

template <class T>
using PerView = std::vector<std::array<T, 5>>;  // [shot][view]

// The passes of calibrateRig over one set of shots.
class RigShotCalibration {
 public:
  RigShotCalibration(const std::vector<calib::CalibrationImage>& shots, const BoardSpec& board,
                     const RigCalibrationOptions& options, std::vector<std::string> names)
      : shots_(shots),
        board_(board),
        options_(options),
        S_(static_cast<int>(shots.size())),
        nominal_(nominalLayout(shots[0].image.size())),
        P_(board, options, shots[0].image.size(), std::move(names)),
        grey_(static_cast<size_t>(S_)),
        partial_(static_cast<size_t>(S_)),
        method_(static_cast<size_t>(S_)) {
    for (const auto& s : shots) images_.push_back(s.image);
  }

  StatusOr<RigCalibration> run();

 private:
  void detectWholeBoards();
  void addDetection(int s, int v, const calib::Detection& d);
  void labelPartials();
  cv::Mat validMask(const ViewLayout& layout, int v) const;
  RigCalibration provisional();
  void secondLook();
  void predictMissingCorners();

  const std::vector<calib::CalibrationImage>& shots_;
  const BoardSpec& board_;
  const RigCalibrationOptions& options_;
  const int S_;
  const ViewLayout nominal_;
  RigProblem P_;
  detail::AdjustmentResult fit_;
  std::vector<cv::Mat> images_;
  PerView<cv::Mat> grey_;  // cropped + flipped views of every shot, kept for the later passes
  PerView<std::optional<calib::PartialGrid>> partial_;  // boards cut by the view edge, not yet labelled
  PerView<std::string> method_;                         // how each view's corners were found
};

// The centre view's labelling defines the board frame of the shot; a mirror view must agree with it.
void RigShotCalibration::addDetection(int s, int v, const calib::Detection& d) {
  const bool ambiguous = v != 0 && !d.orientation_unique;
  for (size_t k = 0; k < d.ids.size(); ++k)
    P_.addCorner(s, v, d.ids[k], viewToFull(nominal_, static_cast<View>(v), d.corners[k]), d.method,
                 ambiguous);
}

void RigShotCalibration::detectWholeBoards() {
  PerView<std::optional<calib::Detection>> complete(static_cast<size_t>(S_));
  cv::parallel_for_(cv::Range(0, S_), [&](const cv::Range& r) {
    for (int s = r.start; s < r.end; ++s) {
      auto split = splitMultiview(calib::toGray8(shots_[static_cast<size_t>(s)].image), nominal_);
      if (!split.ok()) continue;
      for (int v = 0; v < 5; ++v) {
        grey_[static_cast<size_t>(s)][static_cast<size_t>(v)] = split->view[static_cast<size_t>(v)];
        const cv::Mat& g = split->view[static_cast<size_t>(v)];
        auto d = calib::detectChessboard(g, board_, options_.detect);
        if (d)
          complete[static_cast<size_t>(s)][static_cast<size_t>(v)] = d;
        else
          partial_[static_cast<size_t>(s)][static_cast<size_t>(v)] =
              findPartialBoard(g, board_, options_.detect);
      }
    }
  });
  for (int s = 0; s < S_; ++s)
    for (int v = 0; v < 5; ++v)
      if (const auto& d = complete[static_cast<size_t>(s)][static_cast<size_t>(v)]) {
        method_[static_cast<size_t>(s)][static_cast<size_t>(v)] = d->method;
        addDetection(s, v, *d);
      }
}

// Boards cut by the view edge: identified from where the centre pose and the current mirror put them.
void RigShotCalibration::labelPartials() {
  for (int s = 0; s < S_; ++s) {
    if (!P_.shotUsed(s)) continue;
    for (int v = 1; v < 5; ++v) {
      auto& g = partial_[static_cast<size_t>(s)][static_cast<size_t>(v)];
      if (!g || P_.count(s, v) > 0) continue;
      const auto full = detail::predictFull(P_, s, v);
      std::vector<cv::Point2f> pred;  // in view coordinates, like the grid
      for (const auto& p : full) pred.emplace_back(fullToView(nominal_, static_cast<View>(v), p));
      auto lab = calib::labelPartialGrid(*g, board_, pred, 0.4 * g->corner_spacing_px);
      if (!lab) continue;
      method_[static_cast<size_t>(s)][static_cast<size_t>(v)] = "partial-sb";
      for (size_t k = 0; k < lab->ids.size(); ++k)
        P_.addCorner(s, v, lab->ids[k], viewToFull(nominal_, static_cast<View>(v), lab->corners[k]),
                     "partial-sb");
      g.reset();
    }
  }
}

// This view's region of the calibrated layout, in the nominal crop's (flipped) coordinates.
cv::Mat RigShotCalibration::validMask(const ViewLayout& layout, int v) const {
  const cv::Rect& nr = nominal_.roi[static_cast<size_t>(v)];
  cv::Mat valid = layout.labels(nr) == v;
  if (viewFlip(static_cast<View>(v)) != calib::Flip::kNone)
    cv::flip(valid, valid, viewFlip(static_cast<View>(v)) == calib::Flip::kHorizontal ? 1 : 0);
  return valid;
}

// The rig as the current estimate has it, with its tube and layout.
RigCalibration RigShotCalibration::provisional() {
  RigCalibration tmp;
  detail::finish(P_, fit_, &tmp);
  detail::defaultTubeAndVolume(P_, &images_, &tmp);
  return tmp;
}

// Views where nothing was found, with the other views' pixels masked out (a neighbouring view's board next
// to this one confuses the detectors), now that the layout is known.
void RigShotCalibration::secondLook() {
  const RigCalibration tmp = provisional();
  PerView<std::optional<calib::Detection>> found(static_cast<size_t>(S_));
  cv::parallel_for_(cv::Range(0, S_), [&](const cv::Range& r) {
    for (int s = r.start; s < r.end; ++s)
      for (int v = 0; v < 5; ++v) {
        if (P_.count(s, v) > 0) continue;
        const cv::Mat valid = validMask(tmp.rig.layout, v);
        if (cv::countNonZero(valid) == 0) continue;
        cv::Mat g = grey_[static_cast<size_t>(s)][static_cast<size_t>(v)].clone();
        g.setTo(cv::mean(g, valid)[0], ~valid);
        auto& d = found[static_cast<size_t>(s)][static_cast<size_t>(v)];
        auto& partial = partial_[static_cast<size_t>(s)][static_cast<size_t>(v)];
        d = calib::detectChessboard(g, board_, options_.detect);
        if (d)
          partial.reset();
        else if (!partial)
          partial = findPartialBoard(g, board_, options_.detect);
      }
  });
  const CameraModel cam = detail::cameraOf(P_.state.intr, P_.image_size);
  bool added = false;
  for (int s = 0; s < S_; ++s)
    for (int v = 0; v < 5; ++v) {
      const auto& d = found[static_cast<size_t>(s)][static_cast<size_t>(v)];
      if (!d) continue;
      method_[static_cast<size_t>(s)][static_cast<size_t>(v)] = d->method + "-masked";
      addDetection(s, v, *d);
      added = true;
      if (v != 0 || P_.shotUsed(s)) continue;
      // A centre board found only now gives the shot its pose.
      std::vector<cv::Point3f> obj;
      std::vector<cv::Point2f> img;
      for (size_t k = 0; k < d->ids.size(); ++k) {
        obj.push_back(board_.objectPoint(d->ids[k]));
        img.emplace_back(viewToFull(nominal_, View::kCentre, d->corners[k]));
      }
      cv::Vec3d rv, tv;
      try {
        if (cv::solvePnP(obj, img, cam.Kmat(), cam.distMat(), rv, tv)) {
          P_.state.rvec[static_cast<size_t>(s)] = rv;
          P_.state.tvec[static_cast<size_t>(s)] = tv;
          P_.free.shots[static_cast<size_t>(s)] = true;
          P_.reports[static_cast<size_t>(s)].reason.clear();
        }
      } catch (const cv::Exception&) {
      }
    }
  if (added) {
    for (auto& o : P_.obs)
      if (P_.shotUsed(o.shot)) o.active = true;
    detail::resolveOrientations(P_);
    labelPartials();
    detail::adjust(P_, &fit_);
  } else {
    labelPartials();
  }
}

// Corners the detectors missed (near the sensor or view edge): predicted, refined locally, real saddles kept.
void RigShotCalibration::predictMissingCorners() {
  const RigCalibration tmp = provisional();
  const ViewLayout& layout = tmp.rig.layout;
  for (int s = 0; s < S_; ++s) {
    if (!P_.shotUsed(s)) continue;
    for (int v = 0; v < 5; ++v) {
      std::vector<bool> have(static_cast<size_t>(board_.cornerCount()), false);
      for (const auto& o : P_.obs)
        if (o.shot == s && o.view == v) have[static_cast<size_t>(o.id)] = true;
      const auto full = detail::predictFull(P_, s, v);
      std::vector<cv::Point2f> pred;
      for (const auto& p : full) pred.emplace_back(fullToView(nominal_, static_cast<View>(v), p));
      std::vector<int> missing;
      for (int id = 0; id < board_.cornerCount(); ++id)
        if (!have[static_cast<size_t>(id)]) missing.push_back(id);
      if (missing.empty()) continue;
      std::vector<double> sp;
      for (int id = 0; id + 1 < board_.cornerCount(); ++id)
        if ((id + 1) % board_.cols)
          sp.push_back(cv::norm(pred[static_cast<size_t>(id + 1)] - pred[static_cast<size_t>(id)]));
      const double spacing = detail::medianOf(sp);
      // The nominal crop may hold pixels of other views; refine only inside this view's own region.
      const cv::Mat valid = validMask(layout, v);
      const auto found =
          calib::refinePredictedCorners(grey_[static_cast<size_t>(s)][static_cast<size_t>(v)], board_, pred,
                                        missing, spacing, std::max(1.0, 0.05 * spacing), valid, 4);
      for (size_t k = 0; k < found.ids.size(); ++k)
        P_.addCorner(s, v, found.ids[k], viewToFull(nominal_, static_cast<View>(v), found.corners[k]),
                     "predicted");
      if (!found.ids.empty() && method_[static_cast<size_t>(s)][static_cast<size_t>(v)].empty())
        method_[static_cast<size_t>(s)][static_cast<size_t>(v)] = "predicted";
    }
  }
}

StatusOr<RigCalibration> RigShotCalibration::run() {
  detectWholeBoards();
  detail::addLensViews(P_);
  MVHSI_RETURN_IF_ERROR(detail::initialise(P_));
  detail::initialiseMirrors(P_);
  detail::resolveOrientations(P_);
  detail::initialiseMirrors(P_);
  labelPartials();
  detail::adjust(P_, &fit_);
  labelPartials();  // a better mirror estimate may place boards the start value could not
  secondLook();
  predictMissingCorners();
  detail::adjust(P_, &fit_);
  for (int s = 0; s < S_; ++s)
    for (int v = 0; v < 5; ++v)
      P_.reports[static_cast<size_t>(s)].views[static_cast<size_t>(v)].method =
          method_[static_cast<size_t>(s)][static_cast<size_t>(v)];
  RigCalibration out;
  detail::finish(P_, fit_, &out);
  detail::defaultTubeAndVolume(P_, &images_, &out);
  MVHSI_RETURN_IF_ERROR(detail::checkPairs(out, options_));
  return out;
}

}  // namespace

StatusOr<RigCalibration> calibrateRigFromCorners(const std::vector<CornerObservation>& observations,
                                                 const std::vector<std::string>& shot_names,
                                                 cv::Size image_size, const BoardSpec& board,
                                                 const RigCalibrationOptions& options) {
  RigProblem P(board, options, image_size, shot_names);
  for (const auto& o : observations) {
    if (o.shot < 0 || o.shot >= static_cast<int>(shot_names.size()) || o.id < 0 ||
        o.id >= board.cornerCount())
      return absl::InvalidArgumentError(
          fmt::format("corner observation with shot {} id {} is out of range", o.shot, o.id));
    P.addCorner(o.shot, viewIndex(o.view), o.id, o.pixel, o.method);
  }
  detail::addLensViews(P);
  MVHSI_RETURN_IF_ERROR(detail::initialise(P));
  detail::initialiseMirrors(P);
  detail::AdjustmentResult fit;
  detail::adjust(P, &fit);
  RigCalibration out;
  detail::finish(P, fit, &out);
  detail::defaultTubeAndVolume(P, nullptr, &out);
  MVHSI_RETURN_IF_ERROR(detail::checkPairs(out, options));
  return out;
}

StatusOr<RigCalibration> calibrateRig(const std::vector<calib::CalibrationImage>& shots,
                                      const BoardSpec& board, const RigCalibrationOptions& options) {
  MVHSI_RETURN_IF_ERROR(checkShots(shots, options));
  std::vector<std::string> names;
  for (const auto& s : shots) names.push_back(s.name);
  RigShotCalibration calibration(shots, board, options, std::move(names));
  return calibration.run();
}

}  // namespace mvhsi::views
