// trg physics: a small thread pool over independent jobs (runs of the evaluator). Each job i
// writes only its own result slot, so the results do not depend on the number of threads.
#pragma once

#include <algorithm>
#include <atomic>
#include <exception>
#include <mutex>
#include <thread>
#include <vector>

namespace trg::physics {

/// The number of threads to use for `requested` (0 = all cores), never more than `jobs`.
inline int thread_count(int requested, int jobs) {
  int n = requested > 0 ? requested : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  return std::max(1, std::min(n, jobs));
}

/// Calls job(i) for i in [0, n) on `threads` threads (0 = all cores), in no particular order.
/// The first exception a job throws is rethrown here after every thread has stopped; the jobs
/// not yet started are skipped then.
template <class Job>
void parallel_for(int n, int threads, Job&& job) {
  if (n <= 0) return;
  const int t = thread_count(threads, n);
  std::atomic<int> next{0};
  std::atomic<bool> failed{false};
  std::exception_ptr error;
  std::mutex error_mutex;
  const auto work = [&] {
    for (int i; !failed && (i = next.fetch_add(1)) < n;) {
      try {
        job(i);
      } catch (...) {
        std::lock_guard<std::mutex> lock(error_mutex);
        if (!error) error = std::current_exception();
        failed = true;
      }
    }
  };
  if (t == 1) {
    work();
  } else {
    std::vector<std::thread> pool;
    for (int k = 0; k < t; ++k) pool.emplace_back(work);
    for (auto& th : pool) th.join();
  }
  if (error) std::rethrow_exception(error);
}

}  // namespace trg::physics
