// Work spread over threads: the batch's robots (or ILC trials) taken in turn, each thread with its
// own Pinocchio data. The helper threads are kept between calls (starting one cost ~55 us on this
// machine, a twentieth of an ILC trial).
#pragma once

#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <condition_variable>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

#include "robot.hpp"

namespace pbc {

// Threads that wait for a task, run it, and wait again. One call at a time holds them (`busy`); a
// process forked from this one starts its own (its copy of these threads does not exist).
class Crew {
 public:
  explicit Crew(int size) : pid_(getpid()) {
    for (int i = 0; i < size; ++i) threads_.emplace_back([this] { loop(); });
  }
  int size() const { return static_cast<int>(threads_.size()); }
  pid_t pid() const { return pid_; }
  std::mutex busy;

  // f started on `k` (<= size()) of the threads (f outlives the matching finish()).
  void start(int k, const std::function<void()> &f) {
    std::lock_guard<std::mutex> l(m_);
    task_ = &f;
    pending_ = k;
    takers_ = k;
    ++gen_;
    wake_.notify_all();
  }

  // once the k threads have finished the task started
  void finish() {
    std::unique_lock<std::mutex> l(m_);
    done_.wait(l, [&] { return pending_ == 0; });
    task_ = nullptr;
  }

 private:
  void loop() {
    long seen = 0;
    std::unique_lock<std::mutex> l(m_);
    for (;;) {
      wake_.wait(l, [&] { return gen_ != seen && takers_ > 0; });
      seen = gen_;
      --takers_;
      const std::function<void()> *f = task_;
      l.unlock();
      (*f)();
      l.lock();
      if (--pending_ == 0) done_.notify_all();
    }
  }

  pid_t pid_;
  std::vector<std::thread> threads_;
  std::mutex m_;
  std::condition_variable wake_, done_;
  const std::function<void()> *task_ = nullptr;
  long gen_ = 0;
  int pending_ = 0, takers_ = 0;
};

// The process's crew of `size` helpers (made on first use, and again in a forked child; never
// destroyed: its threads wait until the process ends).
inline Crew &crew(int size) {
  static std::mutex m;
  static Crew *c = nullptr;
  std::lock_guard<std::mutex> g(m);
  if (c == nullptr || c->pid() != getpid() || c->size() < size) c = new Crew(std::max(size, c && c->pid() == getpid() ? c->size() : 0));
  return *c;
}

// Run job(b, work) for b in [0, B) on `threads` threads (the calling one among them), each with its
// own Pinocchio data (the robot's spare Works); called with the GIL released.
template <class Job>
void spread(const Robot &r, int B, int threads, Job &&job) {
  const int T = std::max(1, std::min(threads, B));
  std::atomic<int> next{0};
  const std::function<void()> worker = [&]() {
    std::unique_ptr<Work> w = r.take();
    for (int b = next++; b < B; b = next++) job(b, *w);
    r.give(std::move(w));
  };
  if (T == 1) {
    worker();
    return;
  }
  Crew &c = crew(T - 1);
  std::unique_lock<std::mutex> mine(c.busy, std::try_to_lock);
  if (mine.owns_lock()) {  // T - 1 helpers work beside this thread
    c.start(T - 1, worker);
    worker();
    c.finish();
    return;
  }
  std::vector<std::thread> pool;  // another call holds the crew: threads of this call's own
  for (int i = 1; i < T; ++i) pool.emplace_back(worker);
  worker();
  for (auto &th : pool) th.join();
}

}  // namespace pbc
