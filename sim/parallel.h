// SPDX-License-Identifier: Apache-2.0
// Work spread over OpenCV's worker threads, with per-worker scratch.
#pragma once

#include <functional>

namespace mvhsi::sim {

// Runs fn(item, worker) for items 0..n−1 on OpenCV's worker threads; each worker pulls items from a shared
// counter, so per-worker scratch buffers are allocated once per call, not once per item.
void parallelItems(int n, const std::function<void(int item, int worker)>& fn);
int workerCount();

}  // namespace mvhsi::sim
