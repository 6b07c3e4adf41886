#include "atu/core/parallel.h"

#include <algorithm>
#include <atomic>
#include <condition_variable>
#include <cstdlib>
#include <exception>
#include <mutex>
#include <thread>
#include <vector>

namespace atu {
namespace {

int default_threads() {
  if (const char* env = std::getenv("ATU_NUM_THREADS")) {
    const int n = std::atoi(env);
    if (n > 0) return n;
  }
  return std::max(1u, std::thread::hardware_concurrency());
}

std::atomic<int> g_threads{default_threads()};
thread_local bool t_inside_parallel = false;

// One job at a time: the caller publishes the job, workers and the caller pull chunk indices
// from an atomic counter until none are left.
class Pool {
 public:
  static Pool& instance() {
    static Pool pool;
    return pool;
  }

  void run(int64_t chunks, int threads, const std::function<void(int64_t)>& chunk_fn) {
    std::lock_guard<std::mutex> job_lock(job_mutex_);  // serialise concurrent callers
    ensure_workers(threads - 1);
    {
      std::lock_guard<std::mutex> lock(mutex_);
      job_ = &chunk_fn;
      chunks_ = chunks;
      next_chunk_ = 0;
      active_workers_ = threads - 1;
      finished_workers_ = 0;
      error_ = nullptr;
      ++generation_;
    }
    wake_.notify_all();
    work();
    std::unique_lock<std::mutex> lock(mutex_);
    done_.wait(lock, [&] { return finished_workers_ == active_workers_; });
    job_ = nullptr;
    if (error_) std::rethrow_exception(error_);
  }

  ~Pool() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      stop_ = true;
    }
    wake_.notify_all();
    for (auto& worker : workers_) worker.join();
  }

 private:
  void ensure_workers(int count) {
    while (static_cast<int>(workers_.size()) < count) {
      const int index = static_cast<int>(workers_.size());
      workers_.emplace_back([this, index] { worker_loop(index); });
    }
  }

  void work() {
    t_inside_parallel = true;
    for (;;) {
      const int64_t chunk = next_chunk_.fetch_add(1);
      if (chunk >= chunks_) break;
      try {
        (*job_)(chunk);
      } catch (...) {
        std::lock_guard<std::mutex> lock(mutex_);
        if (!error_) error_ = std::current_exception();
        next_chunk_ = chunks_;  // stop handing out work
      }
    }
    t_inside_parallel = false;
  }

  void worker_loop(int index) {
    uint64_t seen = 0;
    for (;;) {
      {
        std::unique_lock<std::mutex> lock(mutex_);
        wake_.wait(lock, [&] { return stop_ || generation_ != seen; });
        if (stop_) return;
        seen = generation_;
        if (index >= active_workers_) continue;  // not needed for this job
      }
      work();
      {
        std::lock_guard<std::mutex> lock(mutex_);
        ++finished_workers_;
      }
      done_.notify_all();
    }
  }

  std::mutex job_mutex_;
  std::mutex mutex_;
  std::condition_variable wake_;
  std::condition_variable done_;
  std::vector<std::thread> workers_;
  const std::function<void(int64_t)>* job_ = nullptr;
  int64_t chunks_ = 0;
  std::atomic<int64_t> next_chunk_{0};
  int active_workers_ = 0;
  int finished_workers_ = 0;
  uint64_t generation_ = 0;
  std::exception_ptr error_;
  bool stop_ = false;
};

}  // namespace

int num_threads() { return g_threads.load(); }

void set_num_threads(int threads) { g_threads = std::max(1, threads); }

void parallel_for(int64_t begin, int64_t end, int64_t grain,
                  const std::function<void(int64_t, int64_t)>& fn) {
  if (end <= begin) return;
  grain = std::max<int64_t>(1, grain);
  const int64_t n = end - begin;
  const int threads = static_cast<int>(std::min<int64_t>(num_threads(), (n + grain - 1) / grain));
  if (threads <= 1 || t_inside_parallel) {
    fn(begin, end);
    return;
  }
  // A few chunks per thread balance uneven work (tiles with many triangles).
  const int64_t chunks = std::min<int64_t>((n + grain - 1) / grain, int64_t{threads} * 4);
  const int64_t chunk_size = (n + chunks - 1) / chunks;
  const std::function<void(int64_t)> chunk_fn = [&](int64_t chunk) {
    const int64_t b = begin + chunk * chunk_size;
    const int64_t e = std::min(end, b + chunk_size);
    if (b < e) fn(b, e);
  };
  Pool::instance().run(chunks, threads, chunk_fn);
}

}  // namespace atu
