// trg: a small pool of worker threads that runs the core's Parallel work (the core has no
// threads of its own). The calling thread works too: a pool of N workers has N - 1 threads.
#pragma once

#include <condition_variable>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

#include "trg/builder.hpp"

namespace trg::service {

class WorkerPool {
 public:
  /// `workers` >= 1; 0 means one per hardware thread.
  explicit WorkerPool(int workers = 0);
  ~WorkerPool();
  WorkerPool(const WorkerPool&) = delete;
  WorkerPool& operator=(const WorkerPool&) = delete;

  int workers() const { return workers_; }
  /// Calls body(i, worker) for i in [0, n) on the pool (the caller is worker 0) and returns when
  /// all are done; an exception from a body is rethrown here (the first one). One run at a time.
  void run(int n, const std::function<void(int i, int worker)>& body);
  /// This pool as the core's Parallel (valid while the pool lives).
  Parallel parallel();

 private:
  void work(int worker);
  void drain(int worker);

  int workers_ = 1;
  std::vector<std::thread> threads_;
  std::mutex mutex_;
  std::condition_variable wake_, done_;
  std::uint64_t job_ = 0;  // generation of the current run
  bool stop_ = false;
  const std::function<void(int, int)>* body_ = nullptr;
  int n_ = 0;
  int next_ = 0;         // next index to hand out (under mutex_)
  int in_progress_ = 0;  // chunks handed out and not finished
  std::exception_ptr error_;
};

}  // namespace trg::service
