#include "service/workers.hpp"

#include <algorithm>

namespace trg::service {

WorkerPool::WorkerPool(int workers) {
  if (workers <= 0) workers = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  workers_ = std::min(workers, 256);
  for (int w = 1; w < workers_; ++w) threads_.emplace_back([this, w] { work(w); });
}

WorkerPool::~WorkerPool() {
  {
    std::lock_guard lock(mutex_);
    stop_ = true;
  }
  wake_.notify_all();
  for (std::thread& t : threads_) t.join();
}

void WorkerPool::drain(int worker) {
  // indices in small chunks, so that uneven items spread over the workers; a worker that wakes
  // late finds nothing left and goes back to sleep: the caller never waits for idle workers,
  // only for chunks in progress (a loaded machine may not run a woken thread for milliseconds)
  for (;;) {
    int begin, end;
    const std::function<void(int, int)>* body;
    {
      std::lock_guard lock(mutex_);
      if (!body_ || next_ >= n_ || error_) return;
      const int chunk = std::max(1, (n_ - next_) / (4 * workers_));
      begin = next_;
      end = std::min(n_, next_ + std::min(chunk, 16));
      next_ = end;
      ++in_progress_;
      body = body_;
    }
    std::exception_ptr error;
    try {
      for (int i = begin; i < end; ++i) (*body)(i, worker);
    } catch (...) {
      error = std::current_exception();
    }
    std::lock_guard lock(mutex_);
    if (error && !error_) error_ = error;
    if (--in_progress_ == 0) done_.notify_all();
  }
}

void WorkerPool::work(int worker) {
  std::uint64_t seen = 0;
  for (;;) {
    {
      std::unique_lock lock(mutex_);
      wake_.wait(lock, [&] { return stop_ || job_ != seen; });
      if (stop_) return;
      seen = job_;
    }
    drain(worker);
  }
}

void WorkerPool::run(int n, const std::function<void(int, int)>& body) {
  if (n <= 0) return;
  if (workers_ == 1 || n == 1) {
    for (int i = 0; i < n; ++i) body(i, 0);
    return;
  }
  {
    std::lock_guard lock(mutex_);
    body_ = &body;
    n_ = n;
    next_ = 0;
    error_ = nullptr;
    ++job_;
  }
  wake_.notify_all();
  drain(0);
  std::exception_ptr error;
  {
    std::unique_lock lock(mutex_);
    done_.wait(lock, [&] { return in_progress_ == 0 && (next_ >= n_ || error_); });
    body_ = nullptr;  // late workers find nothing
    error = error_;
  }
  if (error) std::rethrow_exception(error);
}

Parallel WorkerPool::parallel() {
  Parallel p;
  p.workers = workers_;
  p.run = [this](int n, const std::function<void(int, int)>& body) { run(n, body); };
  return p;
}

}  // namespace trg::service
