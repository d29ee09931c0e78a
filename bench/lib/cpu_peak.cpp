#include "bench/lib/cpu_peak.h"

#include <omp.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <vector>

#if defined(__x86_64__) || defined(__i386__)
#include <immintrin.h>
#define HAPTIC_X86 1
#endif

namespace haptic::bench {

namespace {

// One burst: `iters` rounds of `kChains` independent vector operations, each compiled for its
// instruction set alone (TARGET: a target attribute), so the build's -march does not decide which
// runs. The result keeps the chains observable.
//
// Chains: an FMA result is ready 4 (Zen, Skylake-X, Ice Lake) to 5 (Haswell) cycles after it
// issues and a core has up to two FMA pipes, so 2 × 5 = 10 chains fill it; 12 leave a margin
// and, with the two constants, fit the 16 vector registers of AVX2 (no spills). AVX-512 has 32
// registers: 16 chains.
#define HAPTIC_FMA_BURST(NAME, TARGET, VEC, SET1, FMA, ADD, CHAINS)                         \
  __attribute__((noinline)) TARGET float NAME(long iters) {                         \
    VEC acc[CHAINS];                                                                         \
    _Pragma("GCC unroll 32") for (int i = 0; i < CHAINS; ++i) acc[i] = SET1(1.f + 1e-3f * i); \
    const VEC a = SET1(0.999999f), b = SET1(1e-7f);                                          \
    for (long k = 0; k < iters; ++k) {                                                       \
      _Pragma("GCC unroll 32") for (int i = 0; i < CHAINS; ++i) acc[i] = FMA(acc[i], a, b);  \
    }                                                                                        \
    _Pragma("GCC unroll 32") for (int i = 1; i < CHAINS; ++i) acc[0] = ADD(acc[0], acc[i]);  \
    float out[sizeof(VEC) / 4];                                                              \
    __builtin_memcpy(out, &acc[0], sizeof(out));                                             \
    return out[0];                                                                           \
  }

// Without FMA: separate multiply and add pipes, half the chains on each (1 flop per lane).
#define HAPTIC_MULADD_BURST(NAME, TARGET, VEC, SET1, MUL, ADD, CHAINS)                        \
  __attribute__((noinline)) TARGET float NAME(long iters) {                         \
    VEC acc[CHAINS];                                                                         \
    _Pragma("GCC unroll 32") for (int i = 0; i < CHAINS; ++i) acc[i] = SET1(1.f + 1e-3f * i); \
    const VEC a = SET1(0.999999f), b = SET1(1e-7f);                                          \
    for (long k = 0; k < iters; ++k) {                                                       \
      _Pragma("GCC unroll 32") for (int i = 0; i < CHAINS; i += 2) {                         \
        acc[i] = MUL(acc[i], a);                                                             \
        acc[i + 1] = ADD(acc[i + 1], b);                                                     \
      }                                                                                      \
    }                                                                                        \
    _Pragma("GCC unroll 32") for (int i = 1; i < CHAINS; ++i) acc[0] = ADD(acc[0], acc[i]);  \
    float out[sizeof(VEC) / 4];                                                              \
    __builtin_memcpy(out, &acc[0], sizeof(out));                                             \
    return out[0];                                                                           \
  }

struct Isa {
  const char* name;
  int lanes, chains, flops_per_op;  // flops per lane per vector operation
  float (*burst)(long);
};

#ifdef HAPTIC_X86
HAPTIC_FMA_BURST(burst_avx512, __attribute__((target("avx512f"))), __m512, _mm512_set1_ps, _mm512_fmadd_ps, _mm512_add_ps, 16)
HAPTIC_FMA_BURST(burst_fma256, __attribute__((target("avx,fma"))), __m256, _mm256_set1_ps, _mm256_fmadd_ps, _mm256_add_ps, 12)
HAPTIC_MULADD_BURST(burst_avx, __attribute__((target("avx"))), __m256, _mm256_set1_ps, _mm256_mul_ps, _mm256_add_ps, 12)
HAPTIC_MULADD_BURST(burst_sse2, __attribute__((target("sse2"))), __m128, _mm_set1_ps, _mm_mul_ps, _mm_add_ps, 12)

// Every FMA set the CPU has (the widest is not always the fastest: some cores clock down for
// AVX-512, others split it in two); only without FMA the multiply+add sets.
std::vector<Isa> isas() {
  __builtin_cpu_init();
  std::vector<Isa> v;
  if (__builtin_cpu_supports("avx512f")) v.push_back({"avx512f", 16, 16, 2, burst_avx512});
  if (__builtin_cpu_supports("avx") && __builtin_cpu_supports("fma"))
    v.push_back({__builtin_cpu_supports("avx2") ? "avx2+fma" : "avx+fma", 8, 12, 2, burst_fma256});
  if (v.empty() && __builtin_cpu_supports("avx")) v.push_back({"avx", 8, 12, 1, burst_avx});
  if (v.empty()) v.push_back({"sse2", 4, 12, 1, burst_sse2});
  return v;
}

// The clock, from two dependent chains of 64 instructions per round whose latencies every x86
// core since the Pentium Pro (adds, 1 cycle) and since Core 2 / K8 (64-bit multiplies, 3 cycles)
// shares, so rounds · 64 · latency / seconds is the core's clock while it runs (under KVM too:
// the guest's instructions run on the host's core). Register operands, never immediates: Intel
// Golden Cove and later fold chains of add-immediate at rename (`addq $1` read 20.8 GHz on a
// Sapphire Rapids Xeon). The loop's own counter and branch run on other ports beside the chain.
ClockProbe chain_ghz(long rounds) {
  uint64_t x = 0, y = 3;
  const uint64_t one = 1;
  auto t0 = std::chrono::steady_clock::now();
  for (long k = 0; k < rounds; ++k)
    asm volatile(".rept 64\n\taddq %1, %0\n\t.endr" : "+r"(x) : "r"(one));
  auto t1 = std::chrono::steady_clock::now();
  for (long k = 0; k < rounds; ++k)
    asm volatile(".rept 64\n\timulq %1, %0\n\t.endr" : "+r"(y) : "r"(one));
  auto t2 = std::chrono::steady_clock::now();
  const double add_s = std::chrono::duration<double>(t1 - t0).count();
  const double mul_s = std::chrono::duration<double>(t2 - t1).count();
  return {double(rounds) * 64 / add_s * 1e-9, double(rounds) * 64 * 3 / mul_s * 1e-9};
}
#else
typedef float V4 __attribute__((vector_size(16)));
V4 set1_v4(float f) { return V4{f, f, f, f}; }
V4 fma_v4(V4 a, V4 b, V4 c) { return a * b + c; }
V4 add_v4(V4 a, V4 b) { return a + b; }
HAPTIC_FMA_BURST(burst_generic, , V4, set1_v4, fma_v4, add_v4, 12)
std::vector<Isa> isas() { return {{"generic", 4, 12, 2, burst_generic}}; }
ClockProbe chain_ghz(long) { return {}; }  // no portable cycle-exact chain
#endif

double now_s() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

struct ThreadResult {
  double best_gflops = 0, median_gflops = 0;
  ClockProbe best_clock;
};

// On each thread: bursts of ~1 ms (short enough that many run between the scheduler's
// preemptions on a shared machine), clock bursts between them, for `seconds`.
ThreadResult run_thread(const Isa& isa, double seconds, float& sink) {
  const double flops_per_iter = double(isa.chains) * isa.lanes * isa.flops_per_op;
  long iters = 20000;
  {  // size the burst to ~1 ms
    const double t0 = now_s();
    sink += isa.burst(iters);
    const double s = now_s() - t0;
    iters = std::max<long>(1000, long(double(iters) * 1e-3 / std::max(s, 1e-7)));
  }
  std::vector<double> rates;
  ThreadResult r;
  const double end = now_s() + seconds;
  while (now_s() < end || rates.size() < 5) {
    const ClockProbe c = chain_ghz(2000);
    r.best_clock.add_ghz = std::max(r.best_clock.add_ghz, c.add_ghz);
    r.best_clock.mul_ghz = std::max(r.best_clock.mul_ghz, c.mul_ghz);
    const double t0 = now_s();
    sink += isa.burst(iters);
    rates.push_back(flops_per_iter * double(iters) / (now_s() - t0) * 1e-9);
  }
  std::sort(rates.begin(), rates.end());
  r.best_gflops = rates.back();
  r.median_gflops = rates[rates.size() / 2];
  return r;
}

CpuPeak measure(const Isa& isa, double seconds) {
  const int threads = omp_get_max_threads();
  std::vector<ThreadResult> per(static_cast<size_t>(threads));
  float sink = 0;
#pragma omp parallel num_threads(threads) reduction(+ : sink)
  per[size_t(omp_get_thread_num())] = run_thread(isa, seconds, sink);
  if (sink == 12345.f) std::printf(" ");  // keeps the bursts' results used
  CpuPeak p;
  p.isa = isa.name;
  p.lanes = isa.lanes;
  p.chains = isa.chains;
  p.threads = threads;
  for (const auto& t : per) {
    p.gflops += t.best_gflops;
    p.median_gflops += t.median_gflops;
    p.add_ghz += t.best_clock.add_ghz / threads;
    p.mul_ghz += t.best_clock.mul_ghz / threads;
  }
  // Two chains of different instructions that agree are the clock; where they do not (a core
  // that breaks one of them some new way), the clock is unknown rather than wrong.
  if (p.add_ghz > 0 && p.mul_ghz > 0 && std::abs(p.add_ghz / p.mul_ghz - 1) <= kClockAgreement)
    p.ghz = p.add_ghz;
  if (p.ghz > 0) p.fma_per_cycle = p.gflops / (threads * p.ghz * isa.lanes * 2);
  return p;
}

}  // namespace

CpuPeak measure_cpu_peak(double seconds) {
  CpuPeak best;
  for (const Isa& isa : isas()) {
    const CpuPeak p = measure(isa, seconds);
    if (p.gflops > best.gflops) best = p;
  }
  return best;
}

std::string describe(const CpuPeak& p) {
  char clock[128], b[320];
  if (p.ghz > 0)
    std::snprintf(clock, sizeof clock, "at %.2f GHz (%.2f FMA/cycle/thread)", p.ghz, p.fma_per_cycle);
  else
    std::snprintf(clock, sizeof clock, "clock unknown (add chain %.2f GHz, multiply chain %.2f GHz disagree)",
                  p.add_ghz, p.mul_ghz);
  std::snprintf(b, sizeof b, "%s %d lanes x %d chains, %d threads %s: %.1f GFLOP/s (median burst %.1f)",
                p.isa.c_str(), p.lanes, p.chains, p.threads, clock, p.gflops, p.median_gflops);
  return b;
}

}  // namespace haptic::bench
