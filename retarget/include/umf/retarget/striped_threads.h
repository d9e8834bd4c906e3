// Runs independent items on a few threads, item i on thread i % workers, so
// that what each thread does (and any result built in item order) does not
// depend on timing. An exception thrown by an item reaches the caller once
// every thread has stopped.
#pragma once

#include <functional>

namespace umf {

// Calls fn(i, worker) for i in [0, count) on up to `workers` threads (0: one
// per core), each thread taking `least_per_thread` items or more: starting a
// thread for one small item costs more than the item. The threads are
// OpenMP's (libtorch's own pool): new threads would be started on every
// call, and the pool's threads, still spinning on the cores after the
// model's last product, would contend with them. Inside a parallel region
// it runs on the calling thread alone.
void run_striped(int count, int workers, int least_per_thread, const std::function<void(int, int)>& fn);

}  // namespace umf
