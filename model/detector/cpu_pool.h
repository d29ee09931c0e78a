#pragma once
// The detector CPU path's threads: a small persistent pool whose idle workers spin briefly and
// then sleep. OpenMP's default (spinning at every barrier) is the fastest on an idle machine
// but collapses when the cores are shared: measured here on the 2-core box under other
// people's builds, palm detection with 2 OpenMP threads took a median 1.27 s instead of 30 ms
// (OMP_WAIT_POLICY=ACTIVE) while the same with PASSIVE took 32 ms; this pool behaves like the
// passive one without relying on the environment. Its size is omp_get_max_threads(), so
// OMP_NUM_THREADS sets it as for the rest of the CPU path.
#include <functional>

namespace haptic::detector {

// Runs f(i) for every i in [0, n) (n < 2^32 − 1), the caller and the workers claiming indices one at a time,
// and returns when all have run. Serial when `parallel` is false, n < 2 (or ≥ 2^32 − 1), the
// pool has no workers, another thread is using the pool, or it is called from inside a
// parallel_for (nested: the outer one already spreads the work).
void parallel_for(long n, const std::function<void(long)>& f, bool parallel = true);

int pool_threads();  // the caller included

}  // namespace haptic::detector
