// Work spread over threads: the batch's robots (or ILC trials) taken in turn, each thread with its
// own Pinocchio data.
#pragma once

#include <algorithm>
#include <atomic>
#include <thread>
#include <vector>

#include "robot.hpp"

namespace pbc {

// Run job(b, work) for b in [0, B) on `threads` threads (the calling one among them), each with its
// own Pinocchio data; called with the GIL released.
template <class Job>
void spread(const Robot &r, int B, int threads, Job &&job) {
  const int T = std::max(1, std::min(threads, B));
  std::atomic<int> next{0};
  auto worker = [&]() {
    Work w(r);
    for (int b = next++; b < B; b = next++) job(b, w);
  };
  std::vector<std::thread> pool;
  for (int i = 1; i < T; ++i) pool.emplace_back(worker);
  worker();
  for (auto &th : pool) th.join();
}

}  // namespace pbc
