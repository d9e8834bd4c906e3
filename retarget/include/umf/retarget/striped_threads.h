// Runs independent items on a few threads, item i on thread i % workers, so
// that what each thread does (and any result built in item order) does not
// depend on timing. An exception thrown by an item reaches the caller once
// every thread has stopped.
#pragma once

#include <algorithm>
#include <exception>
#include <thread>
#include <vector>

namespace umf {

// Calls fn(i, worker) for i in [0, count) on up to `workers` threads (0: one
// per core), each thread taking `least_per_thread` items or more: starting a
// thread for one small item costs more than the item.
template <typename Fn>
void run_striped(int count, int workers, int least_per_thread, Fn&& fn) {
  if (workers <= 0) workers = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  workers = std::clamp(workers, 1, std::max(1, count / std::max(1, least_per_thread)));
  std::vector<std::exception_ptr> failed(static_cast<size_t>(workers));
  auto stripe = [&](int worker) {
    try {
      for (int i = worker; i < count; i += workers) fn(i, worker);
    } catch (...) {
      failed[static_cast<size_t>(worker)] = std::current_exception();
    }
  };
  std::vector<std::thread> helpers;
  for (int worker = 1; worker < workers; ++worker) helpers.emplace_back(stripe, worker);
  stripe(0);
  for (auto& helper : helpers) helper.join();
  for (const auto& e : failed)
    if (e) std::rethrow_exception(e);
}

}  // namespace umf
