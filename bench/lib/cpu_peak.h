#pragma once
// The CPU's float32 FMA peak, measured so that it bounds what any kernel (OpenBLAS, Eigen, the
// CPU path) can reach on this machine: every SIMD width the CPU offers is tried (chosen at run
// time, not by the build's -march), each thread keeps enough independent accumulators to fill
// every FMA pipe of its core for the FMA latency, on all the threads the kernels use, and each
// thread's rate is its best short burst (a burst the scheduler did not interrupt), so other
// people's load can lower a kernel's rate but not the peak.
#include <string>

namespace haptic::bench {

// The clock as two dependent chains read it (cpu_peak.cpp): adds and multiplies, in GHz.
struct ClockProbe {
  double add_ghz = 0, mul_ghz = 0;
};
// How far the two may differ and still be the clock (timer and turbo noise between the two
// chains of one probe stay within a few per cent).
constexpr double kClockAgreement = 0.2;

struct CpuPeak {
  std::string isa;          // the instruction set that gave the peak: "avx512f", "avx2+fma", ...
  int lanes = 0;            // float32 lanes per vector of that set (16, 8, 4)
  int chains = 0;           // independent vector accumulators per thread
  int threads = 0;          // OpenMP threads (what the CPU path's kernels use)
  double ghz = 0;           // measured clock: mean over the threads of each one's best; 0 when
                            // the two chains disagree (unknown, never wrong)
  double add_ghz = 0, mul_ghz = 0;  // what each chain read, for the record
  double gflops = 0;        // the peak: sum over the threads of each one's best burst
  double median_gflops = 0; // sum over the threads of each one's median burst (shows load)
  // Per thread and cycle: gflops / (threads · ghz · lanes · 2). 2 on a core with two full-width
  // FMA pipes (Zen 2-4, Skylake and later); a value well below its core's pipe count means
  // the probe is wrong. 0 when the clock is unknown.
  double fma_per_cycle = 0;
};

// Measures for about `seconds` of wall time per instruction set tried.
CpuPeak measure_cpu_peak(double seconds = 0.15);

// "avx2+fma 8 lanes x 12 chains, 2 threads at 3.49 GHz (2.00 FMA/cycle/thread): 223.1 GFLOP/s
// (median burst 210.3)"
std::string describe(const CpuPeak& p);

}  // namespace haptic::bench
