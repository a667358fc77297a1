// SPDX-License-Identifier: Apache-2.0
#include "core/io/ply.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>

#include "core/base/atomic_file.h"
#include "core/io/obj.h"

namespace mvhsi::io {
namespace {

namespace fs = std::filesystem;

class PlyTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           fmt::format("mvhsi_ply_{}_{}", ::getpid(), ::testing::UnitTest::GetInstance()->random_seed());
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
};

PlyData sampleMesh() {
  PlyData d;
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(-50.f, 50.f);
  for (int i = 0; i < 100; ++i) {
    d.positions.emplace_back(u(rng), u(rng), 170.f + u(rng) / 10);
    d.normals.emplace_back(0.f, 0.f, -1.f);
    d.colors.emplace_back(static_cast<uint8_t>(i), static_cast<uint8_t>(2 * i),
                          static_cast<uint8_t>(255 - i));
  }
  d.positions[5] = cv::Vec3f(NAN, NAN, NAN);  // invalid points must survive a round trip
  std::vector<float> conf(100), spread(100);
  for (int i = 0; i < 100; ++i) {
    conf[i] = i / 100.f;
    spread[i] = 0.001f * i;
  }
  EXPECT_TRUE(d.setProperty("confidence", conf).ok());
  EXPECT_TRUE(d.setProperty("spread_mm", spread).ok());
  std::vector<float> pairs(100);
  for (int i = 0; i < 100; ++i) pairs[i] = static_cast<float>(i % 5);
  EXPECT_TRUE(d.setProperty("pairs", pairs, PlyType::kUInt8).ok());
  for (int i = 0; i + 2 < 100; i += 3) d.faces.emplace_back(i, i + 1, i + 2);
  d.comments.push_back("units mm");
  return d;
}

void expectSame(const PlyData& a, const PlyData& b, float tol) {
  ASSERT_EQ(a.positions.size(), b.positions.size());
  for (size_t i = 0; i < a.positions.size(); ++i)
    for (int k = 0; k < 3; ++k) {
      if (std::isnan(a.positions[i][k])) {
        EXPECT_TRUE(std::isnan(b.positions[i][k])) << i;
      } else {
        EXPECT_NEAR(a.positions[i][k], b.positions[i][k], tol) << i;
      }
    }
  ASSERT_EQ(a.normals.size(), b.normals.size());
  for (size_t i = 0; i < a.normals.size(); ++i) EXPECT_EQ(a.normals[i], b.normals[i]);
  ASSERT_EQ(a.colors.size(), b.colors.size());
  for (size_t i = 0; i < a.colors.size(); ++i) EXPECT_EQ(a.colors[i], b.colors[i]) << i;
  ASSERT_EQ(a.properties.size(), b.properties.size());
  for (size_t p = 0; p < a.properties.size(); ++p) {
    EXPECT_EQ(a.properties[p].name, b.properties[p].name);
    EXPECT_EQ(a.properties[p].type, b.properties[p].type) << a.properties[p].name;
    for (size_t i = 0; i < a.properties[p].values.size(); ++i)
      EXPECT_NEAR(a.properties[p].values[i], b.properties[p].values[i], tol);
  }
  EXPECT_EQ(a.faces, b.faces);
  EXPECT_EQ(a.comments, b.comments);
}

class PlyFormatTest : public PlyTest, public ::testing::WithParamInterface<PlyFormat> {};

// Binary, and ASCII with fmt's shortest round-trip formatting: neither loses float precision.
TEST_P(PlyFormatTest, RoundTripKeepsEverythingExactly) {
  const PlyData d = sampleMesh();
  ASSERT_TRUE(writePly(dir_ / "m.ply", d, GetParam()).ok());
  auto r = readPly(dir_ / "m.ply");
  ASSERT_TRUE(r.ok()) << r.status();
  expectSame(d, *r, 0.f);
}

INSTANTIATE_TEST_SUITE_P(Ply, PlyFormatTest,
                         ::testing::Values(PlyFormat::kBinaryLittleEndian, PlyFormat::kAscii),
                         [](const ::testing::TestParamInfo<PlyFormat>& p) {
                           return p.param == PlyFormat::kAscii ? "Ascii" : "Binary";
                         });

TEST_F(PlyTest, AsciiHeaderNamesEveryProperty) {
  ASSERT_TRUE(writePly(dir_ / "m.ply", sampleMesh(), PlyFormat::kAscii).ok());
  auto text = readFile(dir_ / "m.ply");
  ASSERT_TRUE(text.ok());
  EXPECT_NE(text->find("format ascii 1.0"), std::string::npos);
  EXPECT_NE(text->find("property float confidence"), std::string::npos);
  EXPECT_NE(text->find("property uchar red"), std::string::npos);
  EXPECT_NE(text->find("property uchar pairs"), std::string::npos);
}

// A uchar property takes one byte per vertex: values are rounded and clamped, NaN is stored as 0.
TEST_F(PlyTest, UcharPropertiesAreOneByteRoundedAndClamped) {
  PlyData d;
  d.positions.assign(5, cv::Vec3f(1, 2, 3));
  ASSERT_TRUE(d.setProperty("flags", {0.f, 2.4f, 2.6f, 300.f, NAN}, PlyType::kUInt8).ok());
  ASSERT_TRUE(writePly(dir_ / "u.ply", d).ok());
  PlyData f = d;
  f.properties[0].type = PlyType::kFloat32;
  ASSERT_TRUE(writePly(dir_ / "f.ply", f).ok());
  EXPECT_EQ(fs::file_size(dir_ / "f.ply") - fs::file_size(dir_ / "u.ply"), 5u * 3u);
  auto r = readPly(dir_ / "u.ply");
  ASSERT_TRUE(r.ok()) << r.status();
  ASSERT_NE(r->property("flags"), nullptr);
  EXPECT_EQ(r->property("flags")->type, PlyType::kUInt8);
  EXPECT_EQ(r->property("flags")->values, (std::vector<float>{0.f, 2.f, 3.f, 255.f, 0.f}));
}

// A 16-bit property (pixel coordinates) takes two bytes per vertex, reads back as kUInt16 with the same
// integers, and is declared "uint16" (the name meshio reads too), ASCII and binary alike.
TEST_F(PlyTest, UshortPropertiesAreTwoBytesRoundedAndClamped) {
  PlyData d;
  d.positions.assign(5, cv::Vec3f(1, 2, 3));
  ASSERT_TRUE(d.setProperty("u_px", {0.f, 1411.f, 4287.4f, 70000.f, NAN}, PlyType::kUInt16).ok());
  ASSERT_TRUE(writePly(dir_ / "u.ply", d).ok());
  PlyData f = d;
  f.properties[0].type = PlyType::kFloat32;
  ASSERT_TRUE(writePly(dir_ / "f.ply", f).ok());
  EXPECT_EQ(fs::file_size(dir_ / "f.ply") - fs::file_size(dir_ / "u.ply"), 5u * 2u - 1u);  // "float"/"uint16"
  const std::vector<float> want{0.f, 1411.f, 4287.f, 65535.f, 0.f};
  for (PlyFormat format : {PlyFormat::kBinaryLittleEndian, PlyFormat::kAscii}) {
    ASSERT_TRUE(writePly(dir_ / "u.ply", d, format).ok());
    EXPECT_NE(readFile(dir_ / "u.ply")->find("property uint16 u_px\n"), std::string::npos);
    auto r = readPly(dir_ / "u.ply");
    ASSERT_TRUE(r.ok()) << r.status();
    ASSERT_NE(r->property("u_px"), nullptr);
    EXPECT_EQ(r->property("u_px")->type, PlyType::kUInt16);
    EXPECT_EQ(r->property("u_px")->values, want);
  }
}

TEST_F(PlyTest, ColoursAreRgbInTheFile) {
  PlyData d;
  d.positions = {cv::Vec3f(0, 0, 0)};
  d.colors = {cv::Vec3b(10, 20, 30)};  // B,G,R in memory
  ASSERT_TRUE(writePly(dir_ / "c.ply", d, PlyFormat::kAscii).ok());
  auto text = readFile(dir_ / "c.ply");
  ASSERT_TRUE(text.ok());
  EXPECT_NE(text->find("0 0 0 30 20 10\n"), std::string::npos) << *text;
}

TEST_F(PlyTest, ReadsForeignFilesWithQuadsDoublesAndExtraElements) {
  const std::string text =
      "ply\nformat ascii 1.0\ncomment made by hand\nelement vertex 4\nproperty double x\nproperty double y\n"
      "property double z\nproperty float red\nproperty float green\nproperty float blue\nproperty uchar "
      "alpha\n"
      "property short quality\nelement face 1\nproperty list uchar uint vertex_index\nelement edge 1\n"
      "property int vertex1\nproperty int vertex2\nend_header\n"
      "0 0 0 1 0 0 255 7\n1 0 0 0 1 0 255 8\n1 1 0 0 0 1 255 9\n0 1 0 1 1 1 255 10\n4 0 1 2 3\n0 1\n";
  ASSERT_TRUE(writeFileAtomic(dir_ / "f.ply", text).ok());
  auto r = readPly(dir_ / "f.ply");
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_EQ(r->positions.size(), 4u);
  ASSERT_EQ(r->faces.size(), 2u);  // quad → two triangles
  EXPECT_EQ(r->faces[0], cv::Vec3i(0, 1, 2));
  EXPECT_EQ(r->faces[1], cv::Vec3i(0, 2, 3));
  ASSERT_EQ(r->colors.size(), 4u);
  EXPECT_EQ(r->colors[0], cv::Vec3b(0, 0, 255));  // float red 1.0 → R = 255, stored B,G,R
  ASSERT_NE(r->property("quality"), nullptr);
  EXPECT_EQ(r->property("quality")->values[3], 10.f);
  EXPECT_EQ(r->property("alpha"), nullptr);
}

TEST_F(PlyTest, ReadsBigEndianBinary) {
  std::string text =
      "ply\nformat binary_big_endian 1.0\nelement vertex 1\nproperty float x\nproperty float y\n"
      "property float z\nproperty int id\nend_header\n";
  auto be = [&](const void* p) {
    const auto* b = static_cast<const char*>(p);
    for (int i = 3; i >= 0; --i) text.push_back(b[i]);
  };
  const float xyz[3] = {1.5f, -2.25f, 170.125f};
  for (float v : xyz) be(&v);
  const int32_t id = 123456;
  be(&id);
  ASSERT_TRUE(writeFileAtomic(dir_ / "be.ply", text).ok());
  auto r = readPly(dir_ / "be.ply");
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_EQ(r->positions[0], cv::Vec3f(1.5f, -2.25f, 170.125f));
  EXPECT_EQ(r->property("id")->values[0], 123456.f);
}

TEST_F(PlyTest, TruncatedBodyIsDataLoss) {
  ASSERT_TRUE(writePly(dir_ / "m.ply", sampleMesh()).ok());
  auto text = readFile(dir_ / "m.ply");
  ASSERT_TRUE(text.ok());
  ASSERT_TRUE(writeFileAtomic(dir_ / "t.ply", text->substr(0, text->size() - 100)).ok());
  auto r = readPly(dir_ / "t.ply");
  EXPECT_EQ(r.status().code(), absl::StatusCode::kDataLoss) << r.status();
  EXPECT_NE(messageOf(r.status()).find("t.ply"), std::string::npos);
}

TEST_F(PlyTest, MalformedOrMissingFilesGiveClearErrors) {
  ASSERT_TRUE(writeFileAtomic(dir_ / "x.ply", "solid ascii stl\n").ok());
  EXPECT_EQ(readPly(dir_ / "x.ply").status().code(), absl::StatusCode::kInvalidArgument);
  ASSERT_TRUE(writeFileAtomic(dir_ / "y.ply",
                              "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n"
                              "end_header\n1\n")
                  .ok());
  auto no_xyz = readPly(dir_ / "y.ply");
  EXPECT_EQ(no_xyz.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(messageOf(no_xyz.status()).find("x, y or z"), std::string::npos);
  EXPECT_EQ(readPly(dir_ / "missing.ply").status().code(), absl::StatusCode::kNotFound);
}

// Found by fuzzing (tests/fuzz/corpus/ply/regress-*): counts in a corrupt file used to be believed, so a
// 150-byte file asked for terabytes, and a list count or index out of range was converted undefinedly.
TEST_F(PlyTest, CountsBeyondTheFileAreCorruptNotAllocated) {
  const std::string header =
      "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
      "property float z\nelement face 1\n";
  const std::string vertices = "0 0 0\n1 0 0\n0 1 0\n";
  struct Case {
    std::string name, text, message;
  };
  const Case cases[] = {
      {"vertices",
       "ply\nformat binary_little_endian 1.0\nelement vertex 1000000000000\nproperty float x\n"
       "property float y\nproperty float z\nend_header\n" +
           std::string(12, '\0'),
       "element 'vertex' declares 1000000000000 items but the rest of the file holds at most 1"},
      {"list_count",
       header + "property list uint int vertex_indices\nend_header\n" + vertices + "4000000000 0 1 2\n",
       "element 'face', item 0"},
      {"nan_count",
       header + "property list float int vertex_indices\nend_header\n" + vertices + "nan 0 1 2\n",
       "element 'face', item 0"},
      {"index",
       header + "property list uchar double vertex_indices\nend_header\n" + vertices + "3 0 1 1e20\n",
       "face 0 has vertex index 1e+20"},
      {"two_vertex_elements",
       "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\n"
       "property float q\nelement vertex 2\nproperty float x\nproperty float y\nproperty float z\n"
       "property float q\nend_header\n0 0 0 1\n0 0 0 2\n0 0 0 3\n",
       "more than one vertex element"},
      {"no_properties",
       "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\n"
       "element empty 999999999999999\nend_header\n0 0 0\n",
       "element 'empty' has 999999999999999 items but no properties"},
  };
  for (const Case& c : cases) {
    const fs::path path = dir_ / (c.name + ".ply");
    ASSERT_TRUE(writeFileAtomic(path, c.text).ok());
    auto r = readPly(path);
    ASSERT_FALSE(r.ok()) << c.name;
    EXPECT_NE(messageOf(r.status()).find(c.message), std::string::npos) << c.name << ": " << r.status();
  }
}

TEST_F(PlyTest, InconsistentDataIsRejectedBeforeWriting) {
  PlyData d = sampleMesh();
  d.faces.emplace_back(0, 1, 100);  // vertex 100 does not exist
  Status s = writePly(dir_ / "bad.ply", d);
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(messageOf(s).find("vertex 100"), std::string::npos);
  EXPECT_FALSE(fs::exists(dir_ / "bad.ply"));
  PlyData e = sampleMesh();
  EXPECT_FALSE(e.setProperty("sto2", std::vector<float>(3)).ok());  // wrong length
  EXPECT_FALSE(e.setProperty("has space", std::vector<float>(100)).ok());
  EXPECT_FALSE(e.setProperty("x", std::vector<float>(100)).ok());  // would collide with a coordinate
  EXPECT_TRUE(e.setProperty("sto2", std::vector<float>(100, 0.7f)).ok());
  EXPECT_TRUE(e.setProperty("sto2", std::vector<float>(100, 0.6f)).ok());  // replaces
  EXPECT_EQ(e.properties.size(), 4u);  // confidence, spread_mm, pairs, sto2
  EXPECT_EQ(e.property("sto2")->values[0], 0.6f);
}

TEST_F(PlyTest, ObjExportListsVerticesAndOneBasedFaces) {
  PlyData d;
  d.positions = {cv::Vec3f(0, 0, 0), cv::Vec3f(1, 0, 0), cv::Vec3f(0, 1, 0)};
  d.faces = {cv::Vec3i(0, 1, 2)};
  ASSERT_TRUE(writeObj(dir_ / "m.obj", d).ok());
  auto text = readFile(dir_ / "m.obj");
  ASSERT_TRUE(text.ok());
  EXPECT_NE(text->find("v 1 0 0\n"), std::string::npos);
  EXPECT_NE(text->find("f 1 2 3\n"), std::string::npos);
}

}  // namespace
}  // namespace mvhsi::io
