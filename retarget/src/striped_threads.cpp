#include "umf/retarget/striped_threads.h"

#include <omp.h>

#include <algorithm>
#include <atomic>
#include <exception>
#include <thread>
#include <vector>

namespace umf {
namespace {

int threads_for(int count, int workers, int least_per_thread) {
  if (workers <= 0) workers = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  return std::clamp(workers, 1, std::max(1, count / std::max(1, least_per_thread)));
}

// Runs work(worker, workers) on each of `workers` threads, or on the calling
// thread alone (as worker 0 of 1) inside a parallel region; rethrows the
// first exception by worker once all have stopped.
void on_threads(int workers, const std::function<void(int, int)>& work) {
  std::vector<std::exception_ptr> failed(static_cast<size_t>(workers));
  auto guarded = [&](int worker, int threads) {
    try {
      work(worker, threads);
    } catch (...) {
      failed[static_cast<size_t>(worker)] = std::current_exception();
    }
  };
  if (workers == 1 || omp_in_parallel()) {
    guarded(0, 1);
  } else {
#pragma omp parallel num_threads(workers)
    guarded(omp_get_thread_num(), omp_get_num_threads());
  }
  for (const auto& e : failed)
    if (e) std::rethrow_exception(e);
}

}  // namespace

void run_striped(int count, int workers, int least_per_thread, const std::function<void(int, int)>& fn) {
  if (count <= 0) return;
  on_threads(threads_for(count, workers, least_per_thread), [&](int worker, int stride) {
    for (int i = worker; i < count; i += stride) fn(i, worker);
  });
}

void run_claimed(int count, int workers, const std::function<void(int, int)>& fn) {
  if (count <= 0) return;
  std::atomic<int> next{0};
  on_threads(threads_for(count, workers, 1), [&](int worker, int) {
    for (int i = next++; i < count; i = next++) fn(i, worker);
  });
}

}  // namespace umf
