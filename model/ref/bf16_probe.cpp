#include "model/ref/bf16_probe.h"

#include "model/ref/gemm.h"
#include "model/ref/gemm_bf16.h"

#include <algorithm>
#include <chrono>
#include <limits>
#include <random>
#include <vector>

namespace haptic::ref {

double measure_bf16_speedup(int M, int N, int K, int reps) {
  std::mt19937 rng(25);
  std::uniform_real_distribution<float> u(-1.f, 1.f);
  std::vector<float> X(size_t(M) * K), W(size_t(N) * K), Y(size_t(M) * N);
  for (float& v : X) v = u(rng);
  for (float& v : W) v = u(rng);
  const Bf16Weight wb(W.data(), N, K, M, bf16_gemm());
  auto best = [&](auto&& f) {
    f();  // warm-up: kernels built, caches and pages touched
    double t = std::numeric_limits<double>::infinity();
    for (int r = 0; r < std::max(reps, 1); ++r) {
      const auto t0 = std::chrono::steady_clock::now();
      f();
      t = std::min(t, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    }
    return t;
  };
  const double f32 = best([&] { gemm_nt(X.data(), K, W.data(), K, Y.data(), N, M, N, K, 0.f); });
  const double bf16 = best([&] { wb.gemm(X.data(), K, Y.data(), N, M, 0.f); });
  return bf16 > 0 ? f32 / bf16 : 0.0;
}

}  // namespace haptic::ref
