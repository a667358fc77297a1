// SPDX-License-Identifier: Apache-2.0
#include "drivers/frame_camera/aravis_block_id.h"

#include <gtest/gtest.h>

namespace mvhsi::drivers::aravis {
namespace {

TEST(AravisBlockId, FirstFrameIsIndexZeroWhateverItsId) {
  BlockIdUnwrapper u;
  EXPECT_EQ(u.next(65401), 0u);
  EXPECT_EQ(u.next(65402), 1u);
}

TEST(AravisBlockId, SixteenBitIdsWrapFrom65535ToOneSkippingZero) {
  BlockIdUnwrapper u;
  EXPECT_EQ(u.next(65534), 0u);
  EXPECT_EQ(u.next(65535), 1u);
  EXPECT_EQ(u.next(1), 2u);  // 0 is reserved: 65535 is followed by 1, no frame lost
  EXPECT_EQ(u.next(2), 3u);
}

TEST(AravisBlockId, AGapAcrossTheWrapCountsTheLostFrames) {
  BlockIdUnwrapper u;
  EXPECT_EQ(u.next(65533), 0u);
  EXPECT_EQ(u.next(3), 5u);  // 65534, 65535, 1, 2 lost
}

TEST(AravisBlockId, ManyWrapsKeepCounting) {
  BlockIdUnwrapper u;
  uint64_t id = 60000;
  ASSERT_EQ(u.next(id), 0u);
  for (uint64_t i = 1; i <= 200000; ++i) {
    id = id % 65535 + 1;  // 1..65535
    ASSERT_EQ(u.next(id), i) << "at id " << id;
  }
}

TEST(AravisBlockId, ZeroRepeatAndOlderThanFirstAreRefused) {
  BlockIdUnwrapper u;
  EXPECT_EQ(u.next(0), std::nullopt);  // reserved in GigE Vision 1.x
  EXPECT_EQ(u.next(100), 0u);
  EXPECT_EQ(u.next(100), std::nullopt);  // the same frame twice
  EXPECT_EQ(u.next(99), std::nullopt);   // before the first frame of this acquisition
  EXPECT_EQ(u.next(101), 1u);
}

TEST(AravisBlockId, ALateFrameGetsItsOwnIndexWithoutMovingTheNewest) {
  BlockIdUnwrapper u;
  EXPECT_EQ(u.next(10), 0u);
  EXPECT_EQ(u.next(12), 2u);
  EXPECT_EQ(u.next(11), 1u);  // completed after 12 (frame retention)
  EXPECT_EQ(u.next(13), 3u);
}

TEST(AravisBlockId, ResetStartsANewAcquisitionAtZero) {
  BlockIdUnwrapper u;
  EXPECT_EQ(u.next(500), 0u);
  EXPECT_EQ(u.next(501), 1u);
  u.reset();
  EXPECT_EQ(u.next(502), 0u);  // ids do not restart with the acquisition, indexes do
}

TEST(AravisBlockId, SixtyFourBitIdsDoNotWrap) {
  BlockIdUnwrapper u(BlockIdWidth::Plain64);
  EXPECT_EQ(u.next(0), 0u);  // USB3 Vision may start at 0
  EXPECT_EQ(u.next(65535), 65535u);
  EXPECT_EQ(u.next(65536), 65536u);
}

TEST(AravisBlockId, AnIdAbove65535SwitchesToExtendedIds) {
  BlockIdUnwrapper u;
  EXPECT_EQ(u.next(70000), 0u);
  EXPECT_EQ(u.width(), BlockIdWidth::Plain64);
  EXPECT_EQ(u.next(70002), 2u);
}

}  // namespace
}  // namespace mvhsi::drivers::aravis
