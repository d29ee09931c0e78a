// The bench's CPU peak (ref_kernels.h), compiled once per instruction-set level.
#include "model/ref/isa/ref_kernels.h"

#include <Eigen/Core>
#include <omp.h>

#include <algorithm>
#include <chrono>
#include <cstdio>

namespace haptic::ref {
namespace {

// The widest FMA packet of the level this unit is compiled for, through Eigen's packet layer
// (which the CPU path's kernels run on): one loop serves AVX-512, AVX2+FMA and baseline.
using Packet = Eigen::internal::packet_traits<float>::type;
constexpr int kLanes = Eigen::internal::unpacket_traits<Packet>::size;

}  // namespace

double isa::fma_peak_gflops() {
  // Independent FMA chains per thread, enough to cover the FMA latency on two pipes.
  constexpr int kChains = 12;
  const long iters = 160'000'000;  // ~0.1 s per thread at full speed
  double best = 0;
  for (int rep = 0; rep < 5; ++rep) {  // best of five: the machine may be shared
    const auto t0 = std::chrono::steady_clock::now();
    int threads = 1;
    float sink = 0;
#pragma omp parallel reduction(+ : sink)
    {
#pragma omp single
      threads = omp_get_num_threads();
      namespace ei = Eigen::internal;
      Packet acc[kChains];
      for (int i = 0; i < kChains; ++i) acc[i] = ei::pset1<Packet>(float(i) * 1e-3f);
      const Packet a = ei::pset1<Packet>(0.999999f), b = ei::pset1<Packet>(1e-7f);
      for (long k = 0; k < iters / 16; ++k)
        for (int i = 0; i < kChains; ++i) acc[i] = ei::pmadd(acc[i], a, b);
      for (int i = 1; i < kChains; ++i) acc[0] = ei::padd(acc[0], acc[i]);
      sink += ei::pfirst(acc[0]);
    }
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (sink == 12345.f) std::printf(" ");  // keeps the loop observable
    best = std::max(best, double(threads) * (iters / 16) * kChains * kLanes * 2 / s * 1e-9);
  }
  return best;
}

}  // namespace haptic::ref
