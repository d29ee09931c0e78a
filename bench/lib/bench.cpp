#include "bench/lib/bench.h"

#include "model/ref/gemm.h"

#include <omp.h>
#if defined(__x86_64__)
#include <immintrin.h>
#endif

#include <algorithm>
#include <chrono>
#include <vector>

namespace haptic::bench {

Sink::Sink(const std::string& path) {
  if (path.empty()) return;
  f_.open(path);
  if (!f_) throw std::runtime_error("--json " + path + ": cannot open for writing");
}

void Sink::line(const nlohmann::json& j) {
  if (f_.is_open()) f_ << j.dump() << "\n" << std::flush;
}

double median_seconds(const std::function<void()>& f, int repeats) {
  f();  // warm-up: pipeline creation, first touch of memory
  std::vector<double> t;
  for (int i = 0; i < std::max(repeats, 1); ++i) {
    const auto t0 = std::chrono::steady_clock::now();
    f();
    t.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  }
  std::sort(t.begin(), t.end());
  return t[t.size() / 2];
}

// The widest FMA vector this build targets; one loop below serves every width.
#if defined(__AVX512F__)
struct Simd {
  using V = __m512;
  static constexpr int lanes = 16;
  static V set(float x) { return _mm512_set1_ps(x); }
  static V fma(V a, V b, V c) { return _mm512_fmadd_ps(a, b, c); }
  static V add(V a, V b) { return _mm512_add_ps(a, b); }
  static float first(V v) { return _mm512_cvtss_f32(v); }
};
#elif defined(__FMA__)
struct Simd {
  using V = __m256;
  static constexpr int lanes = 8;
  static V set(float x) { return _mm256_set1_ps(x); }
  static V fma(V a, V b, V c) { return _mm256_fmadd_ps(a, b, c); }
  static V add(V a, V b) { return _mm256_add_ps(a, b); }
  static float first(V v) { return _mm256_cvtss_f32(v); }
};
#else
struct Simd {
  using V = float;
  static constexpr int lanes = 1;
  static V set(float x) { return x; }
  static V fma(V a, V b, V c) { return a * b + c; }
  static V add(V a, V b) { return a + b; }
  static float first(V v) { return v; }
};
#endif

double cpu_fma_peak_gflops() {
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
      Simd::V acc[kChains];
      for (int i = 0; i < kChains; ++i) acc[i] = Simd::set(float(i) * 1e-3f);
      const Simd::V a = Simd::set(0.999999f), b = Simd::set(1e-7f);
      for (long k = 0; k < iters / 16; ++k)
        for (int i = 0; i < kChains; ++i) acc[i] = Simd::fma(acc[i], a, b);
      for (int i = 1; i < kChains; ++i) acc[0] = Simd::add(acc[0], acc[i]);
      sink += Simd::first(acc[0]);
    }
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (sink == 12345.f) std::printf(" ");  // keeps the loop observable
    best = std::max(best, double(threads) * (iters / 16) * kChains * Simd::lanes * 2 / s * 1e-9);
  }
  return best;
}

std::string cpu_device_name() { return "cpu (" + ref::gemm_description() + ")"; }

int run(const Options& o) {
  Sink out(o.json);
  if (o.kernels) run_kernels(o, out);
  if (o.e2e) run_e2e(o, out);
  return 0;
}

}  // namespace haptic::bench
