// SPDX-License-Identifier: Apache-2.0
#include "core/recon/mesh.h"

#include <cmath>

namespace mvhsi::recon {

Status TriangleMesh::attachLayer(std::string name, const cv::Mat& layer) {
  if (layer.type() != CV_32F)
    return absl::InvalidArgumentError(fmt::format("mesh layer '{}' must be CV_32F", name));
  if (grid.size() != vertices.size())
    return absl::FailedPreconditionError("mesh has no grid positions (not built from an organised cloud)");
  std::vector<float> values;
  values.reserve(grid.size());
  for (const auto& g : grid) {
    if (g.x < 0 || g.y < 0 || g.x >= layer.cols || g.y >= layer.rows)
      return absl::InvalidArgumentError(
          fmt::format("mesh layer '{}' is {}×{}, smaller than the cloud grid", name, layer.cols, layer.rows));
    values.push_back(layer.at<float>(g));
  }
  io::PlyData probe;
  probe.positions.resize(values.size());
  MVHSI_RETURN_IF_ERROR(probe.setProperty(name, values));
  for (auto& p : properties)
    if (p.name == name) {
      p.values = std::move(values);
      return OkStatus();
    }
  properties.push_back({std::move(name), std::move(values)});
  return OkStatus();
}

double TriangleMesh::surfaceAreaMm2() const {
  double a = 0;
  for (const auto& f : faces) {
    const cv::Vec3d p0(vertices[static_cast<size_t>(f[0])]), p1(vertices[static_cast<size_t>(f[1])]),
        p2(vertices[static_cast<size_t>(f[2])]);
    a += 0.5 * cv::norm((p1 - p0).cross(p2 - p0));
  }
  return a;
}

StatusOr<TriangleMesh> meshFromCloud(const PointCloud& c, const MeshOptions& o) {
  if (o.step < 1) return absl::InvalidArgumentError(fmt::format("mesh step must be ≥ 1, got {}", o.step));
  if (!(o.focal_px > 0))
    return absl::InvalidArgumentError("mesh: focal length of the centre camera is required");
  TriangleMesh m;
  const int W = c.xyz.cols, H = c.xyz.rows, s = o.step;
  const int gw = (W + s - 1) / s, gh = (H + s - 1) / s;
  cv::Mat index(gh, gw, CV_32S, cv::Scalar(-1));
  std::vector<float> conf, spread, npairs, fill, quality;
  const cv::Mat q = c.surfaceQuality();
  std::vector<std::vector<float>> extra(c.layers.size());
  for (int j = 0; j < gh; ++j)
    for (int i = 0; i < gw; ++i) {
      const int u = i * s, v = j * s;
      if (!c.valid(u, v)) continue;
      index.at<int>(j, i) = static_cast<int>(m.vertices.size());
      m.vertices.push_back(c.xyz.at<cv::Vec3f>(v, u));
      if (!c.normals.empty()) m.normals.push_back(c.normals.at<cv::Vec3f>(v, u));
      if (!c.colour.empty()) m.colours.push_back(c.colour.at<cv::Vec3b>(v, u));
      m.grid.emplace_back(u, v);
      conf.push_back(c.confidence.at<float>(v, u));
      spread.push_back(c.spread_mm.at<float>(v, u));
      npairs.push_back(c.pairs.at<uint8_t>(v, u));
      fill.push_back(q.at<uint8_t>(v, u) == kFilled ? 1.f : 0.f);
      quality.push_back(q.at<uint8_t>(v, u));
      for (size_t k = 0; k < c.layers.size(); ++k) extra[k].push_back(c.layers[k].second.at<float>(v, u));
    }
  auto ok_edge = [&](int a, int b) {
    const cv::Vec3f& p = m.vertices[static_cast<size_t>(a)];
    const cv::Vec3f& q = m.vertices[static_cast<size_t>(b)];
    const double z = 0.5 * (p[2] + q[2]);
    const double limit = o.max_edge_factor * s * z / o.focal_px * std::sqrt(2.0);
    return cv::norm(p - q) <= limit;
  };
  for (int j = 0; j + 1 < gh; ++j)
    for (int i = 0; i + 1 < gw; ++i) {
      const int a = index.at<int>(j, i), b = index.at<int>(j, i + 1), cc = index.at<int>(j + 1, i),
                d = index.at<int>(j + 1, i + 1);
      // Image x right, y down, camera looking along +z: (a, cc, b) is counter-clockwise seen from the camera.
      if (a >= 0 && b >= 0 && cc >= 0 && ok_edge(a, b) && ok_edge(a, cc) && ok_edge(b, cc))
        m.faces.emplace_back(a, cc, b);
      if (b >= 0 && cc >= 0 && d >= 0 && ok_edge(b, d) && ok_edge(cc, d) && ok_edge(b, cc))
        m.faces.emplace_back(b, cc, d);
    }
  m.properties.push_back({"confidence", std::move(conf)});
  m.properties.push_back({"spread_mm", std::move(spread)});
  m.properties.push_back({"pairs", std::move(npairs), io::PlyType::kUInt8});
  m.properties.push_back({"filled", std::move(fill), io::PlyType::kUInt8});
  m.properties.push_back({"surface_quality", std::move(quality), io::PlyType::kUInt8});
  for (size_t k = 0; k < c.layers.size(); ++k)
    m.properties.push_back({c.layers[k].first, std::move(extra[k])});
  return m;
}

io::PlyData meshToPly(const TriangleMesh& m) {
  io::PlyData d;
  d.positions = m.vertices;
  d.normals = m.normals;
  d.colors = m.colours;
  d.faces = m.faces;
  d.properties = m.properties;
  if (m.grid.size() == m.vertices.size() && !m.grid.empty()) {
    std::vector<float> us, vs;
    for (const auto& g : m.grid) us.push_back(static_cast<float>(g.x)), vs.push_back(static_cast<float>(g.y));
    d.properties.push_back({"u_px", std::move(us), io::PlyType::kUInt16});
    d.properties.push_back({"v_px", std::move(vs), io::PlyType::kUInt16});
  }
  d.comments.push_back("mvhsi mesh, mm, centre camera frame");
  return d;
}

StatusOr<TriangleMesh> meshFromPly(const io::PlyData& ply) {
  if (ply.faces.empty())
    return absl::InvalidArgumentError("PLY has no faces: a mesh is needed, not a point cloud");
  TriangleMesh m;
  m.vertices = ply.positions;
  m.normals = ply.normals;
  m.colours = ply.colors;
  m.faces = ply.faces;
  const io::PlyProperty* u = ply.property("u_px");
  const io::PlyProperty* v = ply.property("v_px");
  for (const auto& p : ply.properties)
    if (p.name != "u_px" && p.name != "v_px") m.properties.push_back(p);
  if (u && v)
    for (size_t k = 0; k < u->values.size(); ++k)
      m.grid.emplace_back(static_cast<int>(std::lround(u->values[k])),
                          static_cast<int>(std::lround(v->values[k])));
  return m;
}

}  // namespace mvhsi::recon
