#include "model/detector/cpu_pool.h"

#include <omp.h>

#include <algorithm>
#include <atomic>
#include <cstdint>
#include <chrono>
#include <condition_variable>
#include <memory>
#include <mutex>
#include <thread>
#include <vector>

namespace haptic::detector {

namespace {

// How long an idle thread spins before it sleeps: long enough to bridge the gap between two
// operators of a graph (a few µs), short enough to give the core back when it is shared.
constexpr auto kSpin = std::chrono::microseconds(50);

// Set while a thread runs a job's index: a parallel_for from inside one runs serially (the
// pool is busy with the outer job; never try to lock the pool's mutex a second time).
thread_local bool t_in_job = false;

// One job at a time: `next_` holds the job's generation (high 32 bits) and its next index
// (low 32 bits; n < 2^32 − 1), so a worker claims an index of the current job only (a
// compare-and-swap, with f_ and n_ read between its load of next_ and the swap),
// and a worker that wakes late, after the job is done, claims nothing and delays no one. The
// caller waits only for indices that were claimed.
class Pool {
 public:
  explicit Pool(int workers) {
    for (int i = 0; i < workers; ++i) threads_.emplace_back([this] { work(); });
  }
  ~Pool() {
    {
      std::lock_guard<std::mutex> l(m_);
      stop_ = true;
    }
    wake_.notify_all();
    for (auto& t : threads_) t.join();
  }
  int workers() const { return int(threads_.size()); }
  std::mutex& busy() { return busy_; }

  void run(long n, const std::function<void(long)>& f) {
    const uint64_t gen = (next_.load() >> 32) + 1;
    // First close every claim: a worker still holding a value of the last job fails its
    // compare-and-swap, and one reading this sentinel finds no index left (i ≥ any n), so
    // none can pair the new f_ / n_ with an old index while they are being written.
    next_.store((gen << 32) | 0xffffffffu);
    f_.store(&f);
    n_.store(n);
    completed_.store(0);
    {
      std::lock_guard<std::mutex> l(m_);
      next_.store(gen << 32);
    }
    wake_.notify_all();
    claim(gen);
    // Wait for the indices the workers hold: spin, then sleep.
    const auto t0 = std::chrono::steady_clock::now();
    while (completed_.load() < n) {
      if (std::chrono::steady_clock::now() - t0 > kSpin) {
        std::unique_lock<std::mutex> l(m_);
        done_.wait(l, [&] { return completed_.load() >= n; });
        break;
      }
      std::this_thread::yield();
    }
  }

 private:
  // Runs indices of job `gen` until none is left (or the job is no longer current).
  void claim(uint64_t gen) {
    for (;;) {
      uint64_t v = next_.load();
      if ((v >> 32) != gen) return;
      const std::function<void(long)>* f = f_.load();
      const long n = n_.load();
      const long i = long(v & 0xffffffffu);
      if (i >= n) return;
      if (!next_.compare_exchange_weak(v, v + 1)) continue;
      t_in_job = true;
      (*f)(i);
      t_in_job = false;
      if (completed_.fetch_add(1) + 1 == n) {
        std::lock_guard<std::mutex> l(m_);
        done_.notify_all();
      }
    }
  }

  void work() {
    uint64_t seen = 0;
    for (;;) {
      const auto t0 = std::chrono::steady_clock::now();
      while ((next_.load() >> 32) == seen && std::chrono::steady_clock::now() - t0 < kSpin)
        std::this_thread::yield();
      {
        std::unique_lock<std::mutex> l(m_);
        wake_.wait(l, [&] { return stop_ || (next_.load() >> 32) != seen; });
        if (stop_) return;
        seen = next_.load() >> 32;
      }
      claim(seen);
    }
  }

  std::vector<std::thread> threads_;
  std::mutex m_, busy_;
  std::condition_variable wake_, done_;
  std::atomic<uint64_t> next_{0};
  std::atomic<const std::function<void(long)>*> f_{nullptr};
  std::atomic<long> n_{0};
  std::atomic<long> completed_{0};
  bool stop_ = false;
};

Pool& pool() {
  static Pool p(std::max(omp_get_max_threads(), 1) - 1);
  return p;
}

}  // namespace

int pool_threads() { return pool().workers() + 1; }

void parallel_for(long n, const std::function<void(long)>& f, bool parallel) {
  Pool& p = pool();
  if (!parallel || n < 2 || n >= long(0xffffffffu) || p.workers() == 0 || t_in_job) {
    for (long i = 0; i < n; ++i) f(i);
    return;
  }
  std::unique_lock<std::mutex> l(p.busy(), std::try_to_lock);
  if (!l.owns_lock()) {  // another graph is using the pool: run here
    for (long i = 0; i < n; ++i) f(i);
    return;
  }
  p.run(n, f);
}

}  // namespace haptic::detector
