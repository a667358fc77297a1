// SPDX-License-Identifier: Apache-2.0
#include "core/base/atomic_file.h"

#include <gtest/gtest.h>

#include <filesystem>

namespace mvhsi {
namespace {

namespace fs = std::filesystem;

class AtomicFileTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("mvhsi-atomic-" + std::to_string(::getpid()) + "-" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
};

TEST_F(AtomicFileTest, WritesAndReplacesWholeFile) {
  ASSERT_TRUE(writeFileAtomic(dir_ / "a.json", "first").ok());
  ASSERT_TRUE(writeFileAtomic(dir_ / "a.json", "second, longer").ok());
  auto content = readFile(dir_ / "a.json");
  ASSERT_TRUE(content.ok());
  EXPECT_EQ(*content, "second, longer");
  // No temporaries are left behind.
  int files = 0;
  for ([[maybe_unused]] auto& e : fs::directory_iterator(dir_)) ++files;
  EXPECT_EQ(files, 1);
}

TEST_F(AtomicFileTest, FailedWriterLeavesOldFileUntouched) {
  ASSERT_TRUE(writeFileAtomic(dir_ / "frame.tiff", "old").ok());
  Status st = writeFileAtomicWith(dir_ / "frame.tiff", [](const fs::path& tmp) {
    EXPECT_TRUE(isAtomicWriteTemporary(tmp));
    return absl::DataLossError("encoder failed half way");
  });
  EXPECT_EQ(st.code(), absl::StatusCode::kDataLoss);
  EXPECT_EQ(*readFile(dir_ / "frame.tiff"), "old");
  int files = 0;
  for ([[maybe_unused]] auto& e : fs::directory_iterator(dir_)) ++files;
  EXPECT_EQ(files, 1);
}

TEST_F(AtomicFileTest, MissingDirectoryIsAClearError) {
  Status st = writeFileAtomic(dir_ / "no" / "such" / "dir" / "x", "data");
  EXPECT_EQ(st.code(), absl::StatusCode::kNotFound);
  EXPECT_NE(messageOf(st).find("no/such/dir"), std::string::npos) << st;
}

TEST(AtomicFileNames, RecognisesOnlyItsTemporaries) {
  EXPECT_TRUE(isAtomicWriteTemporary(".manifest.json.tmp-AbC123"));
  EXPECT_FALSE(isAtomicWriteTemporary("manifest.json"));
  EXPECT_FALSE(isAtomicWriteTemporary(".tmp-AbC123"));
}

}  // namespace
}  // namespace mvhsi
