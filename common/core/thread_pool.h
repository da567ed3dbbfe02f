#pragma once
// A fixed pool of worker threads (the server's job pool and the alpha sweep's
// per-point parallelism). Tasks are std::function<void()>; submit() returns a
// future. Destruction drains the queue and joins every worker: no detached
// threads.
//
// BLAS threading policy: OpenBLAS runs its own threads inside each call. A pool
// of W workers on a machine of N cores sets the BLAS thread count to
// max(1, N / W), so W x BLAS threads <= N (no oversubscription). The setting
// is process-wide (openblas_set_num_threads); the most recent pool wins.

#include <condition_variable>
#include <deque>
#include <functional>
#include <future>
#include <mutex>
#include <thread>
#include <vector>

namespace ase {

class ThreadPool {
 public:
  /// workers <= 0 means std::thread::hardware_concurrency().
  explicit ThreadPool(int workers = 0, bool set_blas_policy = true);
  ~ThreadPool();
  ThreadPool(const ThreadPool&) = delete;
  ThreadPool& operator=(const ThreadPool&) = delete;

  int size() const { return static_cast<int>(threads_.size()); }
  /// Tasks queued, not yet started.
  size_t pending() const;

  template <class F>
  auto submit(F&& f) -> std::future<decltype(f())> {
    using R = decltype(f());
    auto task = std::make_shared<std::packaged_task<R()>>(std::forward<F>(f));
    std::future<R> fut = task->get_future();
    enqueue([task] { (*task)(); });
    return fut;
  }

  /// Runs body(i) for i in [0, count) on the pool and waits; rethrows the
  /// first exception. Safe to call from a pool thread (runs inline then, so a
  /// job running on the pool does not deadlock waiting for its own workers).
  void parallel_for(int count, const std::function<void(int)>& body);

  static int hardware_cores();

 private:
  void enqueue(std::function<void()> task);
  void worker_loop();

  mutable std::mutex mutex_;
  std::condition_variable cv_;
  std::deque<std::function<void()>> queue_;
  std::vector<std::thread> threads_;
  bool stopping_ = false;
};

}  // namespace ase
