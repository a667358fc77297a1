// SPDX-License-Identifier: Apache-2.0
#include "drivers/frame_camera/aravis_block_id.h"

namespace mvhsi::drivers::aravis {

namespace {
constexpr int64_t kRing16 = 65535;  // ids 1..65535
}

void BlockIdUnwrapper::reset() {
  started_ = false;
  last_id_ = 0;
  last_index_ = 0;
}

std::optional<uint64_t> BlockIdUnwrapper::next(uint64_t block_id) {
  if (width_ == BlockIdWidth::Wrapping16 && block_id > uint64_t(kRing16)) width_ = BlockIdWidth::Plain64;
  if (width_ == BlockIdWidth::Wrapping16 && block_id == 0) return std::nullopt;
  if (!started_) {
    started_ = true;
    last_id_ = block_id;
    last_index_ = 0;
    return 0;
  }
  int64_t delta = 0;
  if (width_ == BlockIdWidth::Plain64) {
    delta = int64_t(block_id - last_id_);
  } else {
    // Distance on the ring 1..65535; a step of more than half the ring is a late (older) frame.
    delta = ((int64_t(block_id) - int64_t(last_id_)) % kRing16 + kRing16) % kRing16;
    if (delta > kRing16 / 2) delta -= kRing16;
  }
  if (delta == 0) return std::nullopt;
  const int64_t index = last_index_ + delta;
  if (index < 0) return std::nullopt;
  if (delta > 0) {
    last_id_ = block_id;
    last_index_ = index;
  }
  return uint64_t(index);
}

}  // namespace mvhsi::drivers::aravis
