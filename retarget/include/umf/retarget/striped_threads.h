// Runs independent items on a few threads: striped, item i on thread
// i % workers, so that what each thread does does not depend on timing, or
// claimed, each thread taking the next item nobody has, for items of unequal
// cost. An exception thrown by an item reaches the caller once every thread
// has stopped.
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

// Calls fn(i, worker) for i in [0, count) on up to `workers` threads, as
// run_striped does, but each thread takes the lowest item not yet taken:
// items start in increasing order, and which thread runs which depends on
// timing, so fn must write only to its item's own results.
void run_claimed(int count, int workers, const std::function<void(int, int)>& fn);

}  // namespace umf
