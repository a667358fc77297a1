// SPDX-License-Identifier: Apache-2.0
// The capture's frame writer: frames land in the order they were taken with their checksums, `done` runs
// once each is on disk, the queue is bounded, and after a failed write (a full disk) nothing more is
// written and the failure is what the capture sees.
#include "daemon/sequencer/frame_writer.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <future>
#include <latch>

#include "core/base/sha256.h"
#include "tests/daemon/temp_dir.h"

namespace mvhsi::daemon {
namespace {

namespace fs = std::filesystem;
using namespace std::chrono_literals;
using ::testing::HasSubstr;

class FrameWriterTest : public testing::TempDirTest {
 protected:
  void open(StorageHooks hooks = {}) {
    store_ = std::make_unique<CaptureStore>(dir_, std::move(hooks));
    ASSERT_TRUE(store_->init().ok());
    ASSERT_TRUE(store_->createCapture(kId).ok());
  }
  static FrameWriter::Frame frame(int band, std::function<Status(StatusOr<FileEntry>)> done) {
    return {.file = fmt::format("spectral/band_{:02d}.tiff", band),
            .role = "band",
            .pixels = cv::Mat(32, 48, CV_16UC1, cv::Scalar(100 * (band + 1))),
            .tags = {},
            .done = std::move(done)};
  }
  static constexpr const char* kId = "20261224T120000Z-abcdef";
  std::unique_ptr<CaptureStore> store_;
};

TEST_F(FrameWriterTest, FramesLandInOrderWithTheirChecksums) {
  open();
  std::mutex m;
  std::vector<FileEntry> landed;
  {
    FrameWriter w(*store_, kId);
    for (int b = 0; b < 6; ++b)
      w.submit(frame(b, [&](StatusOr<FileEntry> e) {
        if (!e.ok()) return e.status();
        // `done` runs once the file is on disk under its final name.
        EXPECT_TRUE(fs::exists(store_->captureDir(kId) / e->path));
        std::lock_guard lock(m);
        landed.push_back(*e);
        return OkStatus();
      }));
    EXPECT_TRUE(w.drain().ok());
  }
  ASSERT_EQ(landed.size(), 6u);
  for (int b = 0; b < 6; ++b) {
    EXPECT_EQ(landed[b].path, fmt::format("spectral/band_{:02d}.tiff", b));
    EXPECT_EQ(*sha256File(store_->captureDir(kId) / landed[b].path), landed[b].sha256);
  }
}

TEST_F(FrameWriterTest, SubmitBlocksWhileTheQueueIsFull) {
  open();
  std::latch release(1);
  FrameWriter w(*store_, kId, /*max_waiting=*/2);
  // The first frame's `done` holds the writer; two more fill the queue; the fourth must wait.
  w.submit(frame(0, [&](StatusOr<FileEntry> e) {
    release.wait();
    return e.status();
  }));
  w.submit(frame(1, {}));
  w.submit(frame(2, {}));
  auto fourth = std::async(std::launch::async, [&] { w.submit(frame(3, {})); });
  EXPECT_EQ(fourth.wait_for(300ms), std::future_status::timeout) << "the queue is not bounded";
  release.count_down();
  EXPECT_EQ(fourth.wait_for(10s), std::future_status::ready);
  EXPECT_TRUE(w.drain().ok());
  EXPECT_TRUE(fs::exists(store_->captureDir(kId) / "spectral/band_03.tiff"));
}

TEST_F(FrameWriterTest, AFullDiskStopsTheWritesAndIsTheFailureReported) {
  int writes = 0;
  StorageHooks full;
  full.before_write = [&](const fs::path&, uint64_t) -> Status {
    if (++writes == 2) return absl::ResourceExhaustedError("no space left on the data volume");
    return OkStatus();
  };
  open(std::move(full));
  std::vector<Status> done(4);
  FrameWriter w(*store_, kId);
  for (int b = 0; b < 4; ++b)
    w.submit(frame(b, [&, b](StatusOr<FileEntry> e) {
      done[b] = e.status();
      return e.status();
    }));
  const Status st = w.drain();
  EXPECT_EQ(st.code(), absl::StatusCode::kResourceExhausted);
  EXPECT_THAT(st.message(), HasSubstr("band_01.tiff"));
  EXPECT_EQ(w.status().code(), absl::StatusCode::kResourceExhausted);
  EXPECT_TRUE(done[0].ok());
  EXPECT_EQ(done[1].code(), absl::StatusCode::kResourceExhausted);
  EXPECT_EQ(done[2].code(), absl::StatusCode::kAborted);
  EXPECT_THAT(done[3].message(), HasSubstr("not written: an earlier frame could not be written"));
  EXPECT_EQ(writes, 2);  // nothing was attempted after the failure
  EXPECT_TRUE(fs::exists(store_->captureDir(kId) / "spectral/band_00.tiff"));
  EXPECT_FALSE(fs::exists(store_->captureDir(kId) / "spectral/band_02.tiff"));
}

}  // namespace
}  // namespace mvhsi::daemon
