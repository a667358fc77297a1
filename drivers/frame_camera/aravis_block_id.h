// SPDX-License-Identifier: Apache-2.0
// GVSP block ids → Frame.index. GigE Vision 1.x block ids are 16 bits and run 1..65535: 0 is reserved, so
// after 65535 comes 1 (Aravis' own fake cameras do the same). They do not restart at acquisition start. USB3
// Vision and GigE Vision 2 extended ids are 64 bits and do not wrap. Frame.index counts from 0 at the first
// frame of an acquisition that the host sees (good or damaged), one per block id, so a gap is a lost frame.
#pragma once

#include <cstdint>
#include <optional>

namespace mvhsi::drivers::aravis {

enum class BlockIdWidth {
  Wrapping16,  // GigE Vision 1.x (and Aravis' in-process Fake): 1..65535, then 1
  Plain64,     // USB3 Vision, GigE Vision 2 extended ids
};

class BlockIdUnwrapper {
 public:
  explicit BlockIdUnwrapper(BlockIdWidth width = BlockIdWidth::Wrapping16) : width_(width) {}

  // The index of `block_id` in this acquisition. nullopt for an id that cannot be placed: 0 in the 16-bit
  // space, a repeat of the last id, or an id older than the first frame. An id above 65535 switches a
  // Wrapping16 unwrapper to Plain64 (the camera uses extended ids).
  std::optional<uint64_t> next(uint64_t block_id);

  // Forget the acquisition: the next id becomes index 0.
  void reset();

  BlockIdWidth width() const { return width_; }

 private:
  BlockIdWidth width_;
  bool started_ = false;
  uint64_t last_id_ = 0;    // newest id placed
  int64_t last_index_ = 0;  // its index
};

}  // namespace mvhsi::drivers::aravis
