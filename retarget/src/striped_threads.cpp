#include "umf/retarget/striped_threads.h"

#include <omp.h>

#include <algorithm>
#include <exception>
#include <thread>
#include <vector>

namespace umf {

void run_striped(int count, int workers, int least_per_thread, const std::function<void(int, int)>& fn) {
  if (count <= 0) return;
  if (workers <= 0) workers = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  workers = std::clamp(workers, 1, std::max(1, count / std::max(1, least_per_thread)));
  std::vector<std::exception_ptr> failed(static_cast<size_t>(workers));
  auto stripe = [&](int worker, int stride) {
    try {
      for (int i = worker; i < count; i += stride) fn(i, worker);
    } catch (...) {
      failed[static_cast<size_t>(worker)] = std::current_exception();
    }
  };
  if (workers == 1 || omp_in_parallel()) {
    stripe(0, 1);
  } else {
#pragma omp parallel num_threads(workers)
    stripe(omp_get_thread_num(), omp_get_num_threads());
  }
  for (const auto& e : failed)
    if (e) std::rethrow_exception(e);
}

}  // namespace umf
