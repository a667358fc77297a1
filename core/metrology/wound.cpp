// SPDX-License-Identifier: Apache-2.0
#include "core/metrology/wound.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>
#include <opencv2/imgproc.hpp>

#include "core/metrology/fit.h"

namespace mvhsi::metrology {
namespace {

using P2 = cv::Point2d;

struct Frame {
  Eigen::Vector3d c, e1, e2, n;  // origin, in-plane axes, normal (towards the camera)
  P2 xy(const cv::Point3d& p) const {
    const Eigen::Vector3d d = Eigen::Vector3d(p.x, p.y, p.z) - c;
    return {d.dot(e1), d.dot(e2)};
  }
  double h(const cv::Point3d& p) const { return (Eigen::Vector3d(p.x, p.y, p.z) - c).dot(n); }
  cv::Point3d point(double x, double y, double hh) const {
    const Eigen::Vector3d q = c + x * e1 + y * e2 + hh * n;
    return {q.x(), q.y(), q.z()};
  }
};

Frame frameOf(const PlaneFit& f) {
  Frame fr;
  fr.n = Eigen::Vector3d(f.normal[0], f.normal[1], f.normal[2]);
  fr.c = Eigen::Vector3d(f.centroid.x, f.centroid.y, f.centroid.z);
  fr.e1 = fr.n.unitOrthogonal();
  fr.e2 = fr.n.cross(fr.e1);
  return fr;
}

// h(x, y) = q0 + q1 x + q2 y + q3 x² + q4 xy + q5 y².
struct Quadric {
  double q[6] = {0, 0, 0, 0, 0, 0};
  double at(double x, double y) const {
    return q[0] + q[1] * x + q[2] * y + q[3] * x * x + q[4] * x * y + q[5] * y * y;
  }
  double gx(double x, double y) const { return q[1] + 2 * q[3] * x + q[4] * y; }
  double gy(double x, double y) const { return q[2] + q[4] * x + 2 * q[5] * y; }
};

Quadric fitQuadric(const std::vector<P2>& xy, const std::vector<double>& h, bool plane_only,
                   const std::vector<double>* w = nullptr) {
  const int k = plane_only ? 3 : 6;
  Eigen::MatrixXd A(static_cast<long>(xy.size()), k);
  Eigen::VectorXd b(static_cast<long>(xy.size()));
  for (size_t i = 0; i < xy.size(); ++i) {
    const double x = xy[i].x, y = xy[i].y, s = w ? (*w)[i] : 1.0;
    if (plane_only)
      A.row(static_cast<long>(i)) << s, s * x, s * y;
    else
      A.row(static_cast<long>(i)) << s, s * x, s * y, s * x * x, s * x * y, s * y * y;
    b(static_cast<long>(i)) = s * h[i];
  }
  const Eigen::VectorXd sol = A.colPivHouseholderQr().solve(b);
  Quadric out;
  for (int i = 0; i < k; ++i) out.q[i] = sol(i);
  return out;
}

double signedArea(const std::vector<P2>& p) {
  double a = 0;
  for (size_t i = 0, n = p.size(); i < n; ++i) a += p[i].x * p[(i + 1) % n].y - p[(i + 1) % n].x * p[i].y;
  return 0.5 * a;
}

// ∫1, ∫x, ∫y, ∫x², ∫xy, ∫y² over a polygon (Green's theorem; CCW positive).
struct Moments {
  double a = 0, x = 0, y = 0, xx = 0, xy = 0, yy = 0;
};
Moments moments(const std::vector<P2>& p) {
  Moments m;
  for (size_t i = 0, n = p.size(); i < n; ++i) {
    const P2 &a = p[i], &b = p[(i + 1) % n];
    const double c = a.x * b.y - b.x * a.y;
    m.a += c;
    m.x += (a.x + b.x) * c;
    m.y += (a.y + b.y) * c;
    m.xx += (a.x * a.x + a.x * b.x + b.x * b.x) * c;
    m.yy += (a.y * a.y + a.y * b.y + b.y * b.y) * c;
    m.xy += (a.x * b.y + 2 * a.x * a.y + 2 * b.x * b.y + b.x * a.y) * c;
  }
  m.a /= 2, m.x /= 6, m.y /= 6, m.xx /= 12, m.yy /= 12, m.xy /= 24;
  return m;
}

// Sutherland–Hodgman: `subject` (any simple polygon) clipped by the convex CCW triangle `tri`. The result may
// contain zero-area bridges for concave subjects; areas and moments are unaffected.
std::vector<P2> clipByTriangle(const std::vector<P2>& subject, const P2 tri[3]) {
  std::vector<P2> out = subject, in;
  for (int e = 0; e < 3 && !out.empty(); ++e) {
    const P2 a = tri[e], b = tri[(e + 1) % 3];
    auto side = [&](const P2& p) { return (b.x - a.x) * (p.y - a.y) - (b.y - a.y) * (p.x - a.x); };
    in.swap(out);
    out.clear();
    for (size_t i = 0, n = in.size(); i < n; ++i) {
      const P2 &p = in[i], &q = in[(i + 1) % n];
      const double sp = side(p), sq = side(q);
      if (sp >= 0) out.push_back(p);
      if ((sp >= 0) != (sq >= 0)) {
        const double t = sp / (sp - sq);
        out.emplace_back(p.x + t * (q.x - p.x), p.y + t * (q.y - p.y));
      }
    }
  }
  return out;
}

bool insidePolygon(const std::vector<P2>& poly, const P2& p) {
  bool in = false;
  for (size_t i = 0, j = poly.size() - 1; i < poly.size(); j = i++) {
    if (((poly[i].y > p.y) != (poly[j].y > p.y)) &&
        (p.x < (poly[j].x - poly[i].x) * (p.y - poly[i].y) / (poly[j].y - poly[i].y) + poly[i].x))
      in = !in;
  }
  return in;
}

std::vector<cv::Point3d> vertexPoints(const recon::TriangleMesh& m) {
  std::vector<cv::Point3d> p;
  p.reserve(m.vertices.size());
  for (const auto& v : m.vertices) p.emplace_back(v[0], v[1], v[2]);
  return p;
}

struct Box {
  double xmin, xmax, ymin, ymax;
};

// Mesh vertices within `ring` of the rim polygon outside it (the intact skin around the wound).
void addSkinRing(const std::vector<P2>& poly, const Box& box, double ring, const std::vector<P2>& vxy,
                 const std::vector<double>& vh, std::vector<P2>* lxy, std::vector<double>* lh) {
  for (size_t i = 0; i < vxy.size(); ++i) {
    const P2& q = vxy[i];
    if (q.x < box.xmin - ring || q.x > box.xmax + ring || q.y < box.ymin - ring || q.y > box.ymax + ring)
      continue;
    if (insidePolygon(poly, q)) continue;
    double d = std::numeric_limits<double>::infinity();
    for (size_t k = 0, n = poly.size(); k < n && d > 0; ++k) {
      const P2 &a = poly[k], &b = poly[(k + 1) % n];
      const P2 ab = b - a, aq = q - a;
      const double t = std::clamp(aq.dot(ab) / std::max(1e-18, ab.dot(ab)), 0.0, 1.0);
      d = std::min(d, cv::norm(aq - t * ab));
    }
    if (d <= ring) lxy->push_back(q), lh->push_back(vh[i]);
  }
}

// Raster of lid − bed over the rim polygon (≈ 200 cells across) for the depth over mesh holes: state 0 =
// outside the polygon (depth 0: the lid passes through the rim), 1 = covered, 2 = hole.
struct DepthRaster {
  DepthRaster(const std::vector<P2>& poly, const Box& b) {
    cell = std::max(1e-3, std::max(b.xmax - b.xmin, b.ymax - b.ymin) / 200);
    nx = static_cast<int>(std::ceil((b.xmax - b.xmin) / cell)) + 2;
    ny = static_cast<int>(std::ceil((b.ymax - b.ymin) / cell)) + 2;
    x0 = b.xmin - cell, y0 = b.ymin - cell;
    depth = cv::Mat(ny, nx, CV_64F, cv::Scalar(0));
    state = cv::Mat(ny, nx, CV_8U, cv::Scalar(0));
    for (int j = 0; j < ny; ++j)
      for (int i = 0; i < nx; ++i)
        if (insidePolygon(poly, centre(i, j))) state.at<uint8_t>(j, i) = 2;
  }
  P2 centre(int i, int j) const { return {x0 + (i + 0.5) * cell, y0 + (j + 0.5) * cell}; }
  double cell;
  int nx, ny;
  double x0, y0;  // cell (i, j) centre: (x0 + (i + 0.5)·cell, …)
  cv::Mat depth, state;
};

// One mesh triangle (in the rim frame, heights th) clipped to the rim polygon: its area, volume and depth
// added to `out`, its covered raster cells marked.
// `filled`: whether each vertex is a filled point (the triangle's area and volume count as filled by their
// share).
void addTriangle(P2 t[3], double th[3], bool filled[3], const std::vector<P2>& poly, const Quadric& lid,
                 const Frame& fr, DepthRaster* raster, double* max_depth, WoundMeasurement* out) {
  double a2 = (t[1].x - t[0].x) * (t[2].y - t[0].y) - (t[2].x - t[0].x) * (t[1].y - t[0].y);
  if (std::abs(a2) < 1e-18) return;  // seen edge-on from the rim plane
  if (a2 < 0) {
    std::swap(t[1], t[2]);
    std::swap(th[1], th[2]);
    std::swap(filled[1], filled[2]);
    a2 = -a2;
  }
  const double tx0 = std::min({t[0].x, t[1].x, t[2].x}), tx1 = std::max({t[0].x, t[1].x, t[2].x});
  const double ty0 = std::min({t[0].y, t[1].y, t[2].y}), ty1 = std::max({t[0].y, t[1].y, t[2].y});
  // Height over the triangle as a linear function h = h0 + gx·x + gy·y.
  const double gx = ((th[1] - th[0]) * (t[2].y - t[0].y) - (th[2] - th[0]) * (t[1].y - t[0].y)) / a2;
  const double gy = ((th[2] - th[0]) * (t[1].x - t[0].x) - (th[1] - th[0]) * (t[2].x - t[0].x)) / a2;
  const double h0 = th[0] - gx * t[0].x - gy * t[0].y;
  const std::vector<P2> q = clipByTriangle(poly, t);
  if (q.size() < 3) return;
  DepthRaster& r = *raster;
  for (int j = std::max(0, static_cast<int>((ty0 - r.y0) / r.cell));
       j < std::min(r.ny, static_cast<int>((ty1 - r.y0) / r.cell) + 1); ++j)
    for (int i = std::max(0, static_cast<int>((tx0 - r.x0) / r.cell));
         i < std::min(r.nx, static_cast<int>((tx1 - r.x0) / r.cell) + 1); ++i) {
      if (!r.state.at<uint8_t>(j, i)) continue;
      const P2 c = r.centre(i, j);
      // Inside the (counter-clockwise) triangle?
      auto side = [&](const P2& a, const P2& b) {
        return (b.x - a.x) * (c.y - a.y) - (b.y - a.y) * (c.x - a.x);
      };
      if (side(t[0], t[1]) < 0 || side(t[1], t[2]) < 0 || side(t[2], t[0]) < 0) continue;
      r.depth.at<double>(j, i) = lid.at(c.x, c.y) - (h0 + gx * c.x + gy * c.y);
      r.state.at<uint8_t>(j, i) = 1;
    }
  const Moments m = moments(q);
  if (!(m.a > 1e-15)) return;
  out->projected_area_mm2 += m.a;
  // 3-D area of the clipped part: projected area × the triangle's slope factor.
  out->surface_area_mm2 += m.a * std::sqrt(1 + gx * gx + gy * gy);
  const double lid_int =
      lid.q[0] * m.a + lid.q[1] * m.x + lid.q[2] * m.y + lid.q[3] * m.xx + lid.q[4] * m.xy + lid.q[5] * m.yy;
  const double bed_int = h0 * m.a + gx * m.x + gy * m.y;
  out->volume_mm3 += lid_int - bed_int;
  const double filled_share = (filled[0] + filled[1] + filled[2]) / 3.0;
  out->filled_area_mm2 += filled_share * m.a;
  out->filled_volume_mm3 += filled_share * (lid_int - bed_int);
  const double cx = m.x / m.a, cy = m.y / m.a;
  out->lid_area_mm2 += m.a * std::sqrt(1 + std::pow(lid.gx(cx, cy), 2) + std::pow(lid.gy(cx, cy), 2));
  for (int k = 0; k < 3; ++k) {
    if (!insidePolygon(poly, t[k])) continue;
    const double d = lid.at(t[k].x, t[k].y) - th[k];
    if (d > *max_depth) {
      *max_depth = d;
      out->deepest_point = fr.point(t[k].x, t[k].y, th[k]);
      out->deepest_point_filled = filled[k];
    }
  }
}

// Holes: harmonic interpolation (SOR) of the depth from the covered bed around them and 0 at the rim; the
// uncovered area is the exact polygon − projected area, its mean depth the raster's.
void estimateHoles(DepthRaster* raster, WoundMeasurement* out) {
  DepthRaster& r = *raster;
  int holes = 0;
  for (int j = 0; j < r.ny; ++j)
    for (int i = 0; i < r.nx; ++i) holes += r.state.at<uint8_t>(j, i) == 2;
  const double uncovered = std::max(0.0, out->rim_polygon_area_mm2 - out->projected_area_mm2);
  if (holes > 0 && uncovered > 0) {
    for (int it = 0; it < 5000; ++it) {
      double change = 0;
      for (int j = 1; j + 1 < r.ny; ++j)
        for (int i = 1; i + 1 < r.nx; ++i) {
          if (r.state.at<uint8_t>(j, i) != 2) continue;
          double& d = r.depth.at<double>(j, i);
          const double avg = 0.25 * (r.depth.at<double>(j, i - 1) + r.depth.at<double>(j, i + 1) +
                                     r.depth.at<double>(j - 1, i) + r.depth.at<double>(j + 1, i));
          const double nd = d + 1.9 * (avg - d);
          change = std::max(change, std::abs(nd - d));
          d = nd;
        }
      if (change < 1e-7) break;
    }
    double sum = 0;
    for (int j = 0; j < r.ny; ++j)
      for (int i = 0; i < r.nx; ++i)
        if (r.state.at<uint8_t>(j, i) == 2) sum += r.depth.at<double>(j, i);
    out->hole_area_mm2 = uncovered;
    out->hole_volume_mm3 = sum / holes * uncovered;
  }
  out->total_volume_mm3 = out->volume_mm3 + out->hole_volume_mm3;
}

}  // namespace

StatusOr<WoundMeasurement> measureWound(const recon::TriangleMesh& mesh,
                                        const std::vector<cv::Point3d>& rim_in, const WoundOptions& o) {
  std::vector<cv::Point3d> rim;
  for (const auto& p : rim_in)
    if (std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z)) rim.push_back(p);
  if (rim.size() < 3)
    return absl::InvalidArgumentError(fmt::format("wound rim needs ≥ 3 points, got {}", rim.size()));
  if (mesh.faces.empty()) return absl::InvalidArgumentError("wound measurement needs a mesh with faces");
  MVHSI_ASSIGN_OR_RETURN(PlaneFit plane, fitPlane(rim));
  const Frame fr = frameOf(plane);
  std::vector<P2> poly;
  std::vector<double> hr;
  for (const auto& p : rim) poly.push_back(fr.xy(p)), hr.push_back(fr.h(p));
  if (signedArea(poly) < 0) {
    std::reverse(poly.begin(), poly.end());
    std::reverse(hr.begin(), hr.end());
  }
  WoundMeasurement out;
  out.rim = rim;
  out.plane_normal = plane.normal;
  out.plane_centroid = plane.centroid;
  out.rim_polygon_area_mm2 = signedArea(poly);
  Box box{1e18, -1e18, 1e18, -1e18};
  for (const auto& p : poly)
    box.xmin = std::min(box.xmin, p.x), box.xmax = std::max(box.xmax, p.x),
    box.ymin = std::min(box.ymin, p.y), box.ymax = std::max(box.ymax, p.y);
  std::vector<P2> vxy(mesh.vertices.size());
  std::vector<double> vh(mesh.vertices.size());
  for (size_t i = 0; i < mesh.vertices.size(); ++i) {
    const cv::Point3d p(mesh.vertices[i][0], mesh.vertices[i][1], mesh.vertices[i][2]);
    vxy[i] = fr.xy(p);
    vh[i] = fr.h(p);
  }
  // The lid. A quadratic through the rim alone is not determined (any multiple of the rim's own conic can be
  // added), so the curvature comes from the intact skin in a ring just outside the rim, as far out as half
  // the wound's radius.
  std::vector<P2> lxy = poly;
  std::vector<double> lh = hr;
  const double ring = std::max(1.0, 0.5 * std::sqrt(out.rim_polygon_area_mm2 / M_PI));
  addSkinRing(poly, box, ring, vxy, vh, &lxy, &lh);
  const bool enough_skin = lxy.size() >= poly.size() + 30;
  out.lid = (o.lid == LidModel::kQuadratic && enough_skin) ? LidModel::kQuadratic : LidModel::kPlane;
  const Quadric lid = fitQuadric(lxy, lh, out.lid == LidModel::kPlane);
  double s2 = 0;
  for (size_t i = 0; i < lxy.size(); ++i) s2 += std::pow(lid.at(lxy[i].x, lxy[i].y) - lh[i], 2);
  out.lid_rms_mm = std::sqrt(s2 / double(lxy.size()));
  for (size_t i = 0; i < rim.size(); ++i) out.perimeter_mm += cv::norm(rim[(i + 1) % rim.size()] - rim[i]);

  DepthRaster raster(poly, box);
  const io::PlyProperty* filled_property = nullptr;
  for (const auto& p : mesh.properties)
    if (p.name == "filled" && p.values.size() == mesh.vertices.size()) filled_property = &p;
  const auto filled = [&](int vertex) {
    return filled_property && filled_property->values[static_cast<size_t>(vertex)] > 0.5f;
  };
  double max_depth = -std::numeric_limits<double>::infinity();
  for (const auto& f : mesh.faces) {
    P2 t[3] = {vxy[static_cast<size_t>(f[0])], vxy[static_cast<size_t>(f[1])],
               vxy[static_cast<size_t>(f[2])]};
    double th[3] = {vh[static_cast<size_t>(f[0])], vh[static_cast<size_t>(f[1])],
                    vh[static_cast<size_t>(f[2])]};
    const double tx0 = std::min({t[0].x, t[1].x, t[2].x}), tx1 = std::max({t[0].x, t[1].x, t[2].x});
    const double ty0 = std::min({t[0].y, t[1].y, t[2].y}), ty1 = std::max({t[0].y, t[1].y, t[2].y});
    if (tx1 < box.xmin || tx0 > box.xmax || ty1 < box.ymin || ty0 > box.ymax) continue;
    bool tf[3] = {filled(f[0]), filled(f[1]), filled(f[2])};
    addTriangle(t, th, tf, poly, lid, fr, &raster, &max_depth, &out);
  }
  if (!(out.projected_area_mm2 > 0))
    return absl::FailedPreconditionError(
        "the mesh does not reach inside the wound rim (wrong rim or wrong mesh?)");
  out.max_depth_mm = std::isfinite(max_depth) ? max_depth : 0;
  estimateHoles(&raster, &out);
  out.mean_depth_mm = out.volume_mm3 / out.projected_area_mm2;
  out.coverage = out.projected_area_mm2 / out.rim_polygon_area_mm2;
  return out;
}

StatusOr<std::vector<cv::Point3d>> rimFromPixels(const recon::TriangleMesh& mesh,
                                                 const std::vector<cv::Point2d>& px) {
  if (mesh.grid.size() != mesh.vertices.size() || mesh.grid.empty())
    return absl::FailedPreconditionError(
        "the mesh has no centre-view pixel positions (u_px/v_px); give the rim in mm");
  std::vector<cv::Point3d> rim;
  for (const auto& p : px) {
    double best = std::numeric_limits<double>::infinity();
    size_t bi = 0;
    for (size_t i = 0; i < mesh.grid.size(); ++i) {
      const double d = std::hypot(mesh.grid[i].x - p.x, mesh.grid[i].y - p.y);
      if (d < best) best = d, bi = i;
    }
    if (best > 10)
      return absl::InvalidArgumentError(fmt::format(
          "rim pixel ({}, {}) is {:.0f} px from the nearest reconstructed point", p.x, p.y, best));
    rim.emplace_back(mesh.vertices[bi][0], mesh.vertices[bi][1], mesh.vertices[bi][2]);
  }
  return rim;
}

namespace {

// Mesh vertices in the frame of their best plane (x, y in the plane, h along its normal).
struct HeightSamples {
  std::vector<P2> xy;
  std::vector<double> h;
  double cell = 0;  // raster cell: twice the mesh's sampling distance
};

// Robust global skin: a quadratic height field, iteratively down-weighting points far below it. *sigma is the
// residuals' robust SD.
Quadric robustSkin(const HeightSamples& hs, double* sigma) {
  std::vector<double> w(hs.xy.size(), 1.0);
  Quadric skin;
  for (int it = 0; it < 6; ++it) {
    skin = fitQuadric(hs.xy, hs.h, false, &w);
    std::vector<double> r;
    for (size_t i = 0; i < hs.xy.size(); i += 7)
      r.push_back(std::abs(hs.h[i] - skin.at(hs.xy[i].x, hs.xy[i].y)));
    std::nth_element(r.begin(), r.begin() + static_cast<long>(r.size() / 2), r.end());
    *sigma = std::max(1e-4, 1.4826 * r[r.size() / 2]);
    for (size_t i = 0; i < hs.xy.size(); ++i) {
      const double d = skin.at(hs.xy[i].x, hs.xy[i].y) - hs.h[i];  // depth below the skin
      w[i] = d > 3 * *sigma ? 0.0 : 1.0;
    }
  }
  return skin;
}

// Mean depth below `ref` per raster cell (NaN where no vertex falls); *box is the raster's extent.
void rasterise(const HeightSamples& hs, const Quadric& ref, cv::Rect2d* box, cv::Mat* depth) {
  const double cell = hs.cell;
  double x0 = 1e18, x1 = -1e18, y0 = 1e18, y1 = -1e18;
  for (const auto& p : hs.xy)
    x0 = std::min(x0, p.x), x1 = std::max(x1, p.x), y0 = std::min(y0, p.y), y1 = std::max(y1, p.y);
  *box = cv::Rect2d(x0, y0, x1 - x0, y1 - y0);
  const int W = static_cast<int>(std::ceil((x1 - x0) / cell)) + 1,
            H = static_cast<int>(std::ceil((y1 - y0) / cell)) + 1;
  cv::Mat sum(H, W, CV_64F, cv::Scalar(0)), cnt(H, W, CV_32S, cv::Scalar(0));
  for (size_t i = 0; i < hs.xy.size(); ++i) {
    const int u = static_cast<int>((hs.xy[i].x - x0) / cell), v = static_cast<int>((hs.xy[i].y - y0) / cell);
    sum.at<double>(v, u) += ref.at(hs.xy[i].x, hs.xy[i].y) - hs.h[i];
    ++cnt.at<int>(v, u);
  }
  depth->create(H, W, CV_32F);
  for (int v = 0; v < H; ++v)
    for (int u = 0; u < W; ++u)
      depth->at<float>(v, u) = cnt.at<int>(v, u)
                                   ? static_cast<float>(sum.at<double>(v, u) / cnt.at<int>(v, u))
                                   : std::numeric_limits<float>::quiet_NaN();
}

// Picks the wound component; returns its mask (raster), or empty. A wound is enclosed by skin: regions
// reaching the edge of the reconstructed area (the ground or a table beside the limb, lower than the fitted
// skin) are taken only when nothing else qualifies. With `prior` (the first pass's region), the component
// overlapping it most: the refit refines that wound (far from it the local skin model no longer describes
// the limb).
cv::Mat woundComponent(const cv::Mat& depth, double thr, const cv::Rect2d& box, const cv::Mat& prior,
                       double cell, const Frame& fr, const AutoRimOptions& o) {
  cv::Mat mask = depth > thr;  // NaN compares false
  cv::Mat labels, stats, centroids;
  const int n = cv::connectedComponentsWithStats(mask, labels, stats, centroids, 8);
  int best = -1;
  // Largest closed component, or (with a seed) the one whose centroid is nearest the seed (score =
  // −distance).
  double best_score = -std::numeric_limits<double>::infinity();
  for (int k = 1; k < n; ++k) {
    const double area = stats.at<int>(k, cv::CC_STAT_AREA) * cell * cell;
    if (area < o.min_area_mm2) continue;
    const int l = stats.at<int>(k, cv::CC_STAT_LEFT), t = stats.at<int>(k, cv::CC_STAT_TOP);
    const bool open = l <= 1 || t <= 1 || l + stats.at<int>(k, cv::CC_STAT_WIDTH) >= depth.cols - 1 ||
                      t + stats.at<int>(k, cv::CC_STAT_HEIGHT) >= depth.rows - 1;
    double score = open ? area - 1e12 : area;
    if (!prior.empty()) score = cv::countNonZero((labels == k) & prior);
    if (o.has_seed && prior.empty()) {
      const P2 s = fr.xy(o.seed);
      const double dx = box.x + centroids.at<double>(k, 0) * cell - s.x,
                   dy = box.y + centroids.at<double>(k, 1) * cell - s.y;
      score = -std::hypot(dx, dy) - (open ? 1e12 : 0.0);
    }
    if (score > best_score) best_score = score, best = k;
  }
  if (best < 0) return cv::Mat();
  cv::Mat m = labels == best;
  // Fill holes (islands of skin-level points inside the crater are still wound).
  std::vector<std::vector<cv::Point>> contours;
  cv::findContours(m.clone(), contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_NONE);
  cv::Mat filled(m.size(), CV_8U, cv::Scalar(0));
  cv::drawContours(filled, contours, -1, cv::Scalar(255), cv::FILLED);
  return filled;
}

// Local skin: refit in a ring around the candidate (the heel's curvature changes over the whole view), and
// the candidate found again below it. Leaves everything as it is when the ring has too few points.
void refitAroundCandidate(const HeightSamples& hs, const Frame& fr, const AutoRimOptions& o, Quadric* skin,
                          double* sigma, cv::Rect2d* box, cv::Mat* depth, cv::Mat* cand) {
  const double cell = hs.cell;
  const cv::Moments mm = cv::moments(*cand, true);
  const double cu = mm.m10 / mm.m00, cv_ = mm.m01 / mm.m00;
  const double radius = std::sqrt(mm.m00 / M_PI) * cell;
  const P2 centre(box->x + cu * cell, box->y + cv_ * cell);
  std::vector<P2> rxy;
  std::vector<double> rh;
  for (size_t i = 0; i < hs.xy.size(); ++i) {
    const double r = std::hypot(hs.xy[i].x - centre.x, hs.xy[i].y - centre.y);
    const int u = static_cast<int>((hs.xy[i].x - box->x) / cell),
              v = static_cast<int>((hs.xy[i].y - box->y) / cell);
    if (r < 1.2 * radius || r > 2.5 * radius || cand->at<uint8_t>(v, u)) continue;
    rxy.push_back(hs.xy[i]);
    rh.push_back(hs.h[i]);
  }
  if (rxy.size() <= 50) return;
  const Quadric local = fitQuadric(rxy, rh, false);
  std::vector<double> r;
  for (size_t i = 0; i < rxy.size(); i += 3) r.push_back(std::abs(rh[i] - local.at(rxy[i].x, rxy[i].y)));
  std::nth_element(r.begin(), r.begin() + static_cast<long>(r.size() / 2), r.end());
  *sigma = std::max(1e-4, 1.4826 * r[r.size() / 2]);
  *skin = local;
  rasterise(hs, *skin, box, depth);
  cv::Mat again = woundComponent(*depth, std::max(o.threshold_mm, 5 * *sigma), *box, *cand, cell, fr, o);
  if (!again.empty()) *cand = again;
}

// Unreconstructed cells next to the region (a steep wall the matcher lost) belong to the wound: grow it
// through them (up to 2 mm) so the rim lies on reconstructed skin.
void growThroughHoles(const cv::Mat& depth, double cell, cv::Mat* cand) {
  cv::Mat unknown(depth.size(), CV_8U);
  for (int v = 0; v < depth.rows; ++v)
    for (int u = 0; u < depth.cols; ++u)
      unknown.at<uint8_t>(v, u) = std::isnan(depth.at<float>(v, u)) ? 255 : 0;
  for (int it = 0, n = static_cast<int>(std::ceil(2.0 / cell)); it < n; ++it) {
    cv::Mat grown;
    cv::dilate(*cand, grown, cv::Mat());
    grown &= unknown;
    grown |= *cand;
    if (cv::countNonZero(grown != *cand) == 0) break;
    *cand = grown;
  }
}

}  // namespace

StatusOr<std::vector<cv::Point3d>> detectWoundRim(const recon::TriangleMesh& mesh, const AutoRimOptions& o) {
  const std::vector<cv::Point3d> pts = vertexPoints(mesh);
  if (pts.size() < 100) return absl::InvalidArgumentError("automatic rim: the mesh has too few vertices");
  MVHSI_ASSIGN_OR_RETURN(PlaneFit plane, fitPlane(pts));
  const Frame fr = frameOf(plane);
  HeightSamples hs;
  hs.xy.resize(pts.size());
  hs.h.resize(pts.size());
  for (size_t i = 0; i < pts.size(); ++i) hs.xy[i] = fr.xy(pts[i]), hs.h[i] = fr.h(pts[i]);
  // Sampling distance of the mesh (median edge length) sets the raster cell: twice it, so that every cell
  // of a reconstructed surface holds vertices and empty cells mean holes.
  std::vector<double> edges;
  for (size_t k = 0; k < mesh.faces.size(); k += std::max<size_t>(1, mesh.faces.size() / 20000))
    edges.push_back(cv::norm(mesh.vertices[static_cast<size_t>(mesh.faces[k][0])] -
                             mesh.vertices[static_cast<size_t>(mesh.faces[k][1])]));
  std::nth_element(edges.begin(), edges.begin() + static_cast<long>(edges.size() / 2), edges.end());
  hs.cell = std::max(1e-3, 2 * edges[edges.size() / 2]);
  const double cell = hs.cell;

  // 1. The skin over the whole mesh, and the deepest enclosed depression below it.
  double sigma = 1.0;
  Quadric skin = robustSkin(hs, &sigma);
  cv::Rect2d box;
  cv::Mat depth;
  rasterise(hs, skin, &box, &depth);
  cv::Mat cand = woundComponent(depth, std::max(o.threshold_mm, 5 * sigma), box, cv::Mat(), cell, fr, o);
  if (cand.empty())
    return absl::NotFoundError(fmt::format(
        "automatic rim: no depression deeper than {:.2f} mm and larger than {:.1f} mm² below the fitted skin",
        std::max(o.threshold_mm, 5 * sigma), o.min_area_mm2));
  // 2. The local skin around it.
  refitAroundCandidate(hs, fr, o, &skin, &sigma, &box, &depth, &cand);
  // 3. The holes next to it, then the outline one cell outside the region, lifted onto the fitted skin.
  growThroughHoles(depth, cell, &cand);
  cv::dilate(cand, cand, cv::Mat());
  std::vector<std::vector<cv::Point>> contours;
  cv::findContours(cand, contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_NONE);
  if (contours.empty()) return absl::NotFoundError("automatic rim: no outline");
  const auto& c = *std::max_element(contours.begin(), contours.end(),
                                    [](const auto& a, const auto& b) { return a.size() < b.size(); });
  std::vector<cv::Point> simple;
  cv::approxPolyDP(c, simple, 0.5, true);
  std::vector<cv::Point3d> rim;
  for (const auto& p : simple) {
    // Pixel centres of the raster: cell (u, v) covers [box.x + u·cell, +cell).
    const double x = box.x + (p.x + 0.5) * cell, y = box.y + (p.y + 0.5) * cell;
    rim.push_back(fr.point(x, y, skin.at(x, y)));
  }
  return rim;
}

}  // namespace mvhsi::metrology
