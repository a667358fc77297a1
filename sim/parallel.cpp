// SPDX-License-Identifier: Apache-2.0
#include "sim/parallel.h"

#include <algorithm>
#include <atomic>
#include <opencv2/core.hpp>

namespace mvhsi::sim {

int workerCount() { return std::max(1, cv::getNumThreads()); }

void parallelItems(int n, const std::function<void(int item, int worker)>& fn) {
  if (n <= 0) return;
  const int workers = std::max(1, std::min(n, workerCount()));
  std::atomic<int> next{0};
  cv::parallel_for_(
      cv::Range(0, workers),
      [&](const cv::Range& r) {
        for (int w = r.start; w < r.end; ++w)
          for (int i = next++; i < n; i = next++) fn(i, w);
      },
      workers);
}

}  // namespace mvhsi::sim
