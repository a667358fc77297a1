// SPDX-License-Identifier: Apache-2.0
// processed/files.json: sizes and checksums are taken from where the files were written (results.json) and
// computed once for the rest.
#include "core/capture/processed_files.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "core/base/atomic_file.h"
#include "core/base/sha256.h"
#include "core/capture/results.h"
#include "tests/core/spectral/temp_dir.h"

namespace mvhsi::capture {
namespace {

using ::testing::HasSubstr;

TEST(ProcessedFiles, RecordedChecksumsAreKeptAndTheRestIsHashedOnce) {
  mvhsi::testing::TempDir dir;
  ASSERT_TRUE(writeFileAtomic(dir / "oximetry_sto2.tif", "sto2 map").ok());
  ASSERT_TRUE(writeFileAtomic(dir / "surface.ply", "mesh").ok());
  std::filesystem::create_directories(dir / "reconstruction");
  ASSERT_TRUE(writeFileAtomic(dir / "reconstruction/depth.tiff", "depth").ok());
  ASSERT_TRUE(writeFileAtomic(dir / "processing.log", "$ mvhsi fuse\n").ok());
  Results results;
  // The recorded checksum is taken as written (this one is not the file's: nothing hashes it again) …
  results.files = {
      FileEntry{.path = "oximetry_sto2.tif", .sha256 = std::string(64, 'a'), .bytes = 8, .role = "sto2"},
      // … unless the file on disk is not the size recorded.
      FileEntry{.path = "surface.ply", .sha256 = std::string(64, 'b'), .bytes = 99, .role = "mesh"},
      FileEntry{.path = "reconstruction/depth.tiff",
                .sha256 = std::string(64, 'c'),
                .bytes = 5,
                .role = "reconstruction"}};
  ASSERT_TRUE(writeFileAtomic(dir / kResultsFile, results.dump()).ok());
  ASSERT_TRUE(writeFileAtomic(dir / kProcessedFilesFile, "an older index, not listed").ok());

  auto index = indexProcessedFiles(dir.path());
  ASSERT_TRUE(index.ok()) << index.status();
  std::vector<std::string> paths;
  for (const FileEntry& f : index->files) paths.push_back(f.path);
  EXPECT_THAT(paths, ::testing::ElementsAre("oximetry_sto2.tif", "processing.log",
                                            "reconstruction/depth.tiff", "results.json", "surface.ply"));
  auto entry = [&](const std::string& p) {
    for (const FileEntry& f : index->files)
      if (f.path == p) return f;
    return FileEntry{};
  };
  EXPECT_EQ(entry("oximetry_sto2.tif").sha256, std::string(64, 'a'));
  EXPECT_EQ(entry("oximetry_sto2.tif").role, "sto2");
  EXPECT_EQ(entry("reconstruction/depth.tiff").sha256, std::string(64, 'c'));
  EXPECT_EQ(entry("surface.ply").sha256, sha256Hex("mesh"));
  EXPECT_EQ(entry("surface.ply").bytes, 4u);
  EXPECT_EQ(entry("processing.log").role, "log");
  EXPECT_EQ(entry("results.json").role, "results");
  EXPECT_EQ(entry("results.json").sha256, sha256File(dir / kResultsFile).value());

  auto back = parseProcessedFiles(index->dump());
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(back->toJson(), index->toJson());
}

TEST(ProcessedFiles, WithoutResultsEveryFileIsHashed) {
  mvhsi::testing::TempDir dir;
  ASSERT_TRUE(writeFileAtomic(dir / "bands.txt", "band_00\n").ok());
  ASSERT_TRUE(writeFileAtomic(dir / kResultsFile, "{\"files\": [{\"path\": \"bands.txt\"}]}").ok());
  auto index = indexProcessedFiles(dir.path());
  ASSERT_TRUE(index.ok()) << index.status();
  ASSERT_EQ(index->files.size(), 2u);
  EXPECT_EQ(index->files[0].sha256, sha256Hex("band_00\n"));
  EXPECT_EQ(index->files[0].role, "other");
}

TEST(ProcessedFiles, MalformedIndexesAreRefusedNamingTheFile) {
  EXPECT_THAT(messageOf(parseProcessedFiles("{\"schema\": \"x\"}", "p/files.json").status()),
              HasSubstr("p/files.json: schema 'x'"));
  EXPECT_THAT(
      messageOf(
          parseProcessedFiles(R"({"schema": "mvhsi.processed-files/1", "files": [{"path": "a"}]})").status()),
      HasSubstr("'files[0].sha256'"));
  EXPECT_EQ(parseProcessedFiles("[").status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(readProcessedFiles("/nonexistent").status().code(), absl::StatusCode::kNotFound);
}

}  // namespace
}  // namespace mvhsi::capture
