#include "model/ref/ops_ref.h"

#include "model/io/array.h"

#include "model/ref/gemm.h"
#include "model/ref/isa/ref_kernels.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

namespace haptic::ref {

// Scratch that lives as long as its thread: a fresh page costs ~10 µs on first touch, so the
// hot loops must not allocate.
// Eigen's vectorised reductions (sum, maxCoeff) begin with scalar steps up to the first
// aligned element, so their rounding depends on the buffer's address. Per-thread buffers from
// malloc sit at different alignments on different threads, and OpenMP hands jobs to threads
// in any order, which made the CPU path differ from run to run (issue 8); one alignment for
// every buffer makes it reproducible.
float* scratch(size_t n) {
  constexpr size_t kAlign = 64 / sizeof(float);
  thread_local std::vector<float> s;
  if (s.size() < n + kAlign) s.resize(n + kAlign);
  const auto p = reinterpret_cast<uintptr_t>(s.data());
  return reinterpret_cast<float*>((p + 63) & ~uintptr_t{63});
}

void linear_with(GemmCall gemm, const void* ctx, const float* X, const float* b, float* Y, int M,
                 int N, int K, Act act, const float* R) {
  if (M <= 0 || N <= 0) return;
  if (act == Act::None && (R || b)) {
    // Residual and bias first, then the product accumulates onto them: one pass, no temporary,
    // and Y may alias R.
    ref_kernels().seed_residual(Y, R, b, M, N);
    gemm(ctx, X, Y, M, N, K, 1.f);
    return;
  }
  if (R == Y && R) {
    // GELU before the residual needs the product apart from R.
    float* g = scratch(size_t(M) * N);
    gemm(ctx, X, g, M, N, K, 0.f);
    ref_kernels().add_bias_gelu(g, b, Y, M, N);
    return;
  }
  gemm(ctx, X, Y, M, N, K, 0.f);
  if (b || act != Act::None || R) ref_kernels().bias_act_residual(Y, b, M, N, act, R);
}

void linear(const float* X, const float* W, const float* b, float* Y, int M, int N, int K, Act act,
            const float* R) {
  const GemmCall f32 = [](const void* w, const float* x, float* y, int m, int n, int k, float beta) {
    gemm_nt(x, k, static_cast<const float*>(w), k, y, n, m, n, k, beta);
  };
  linear_with(f32, W, X, b, Y, M, N, K, act, R);
}

void linear_f16w(const float* X, const uint16_t* W, const float* b, float* Y, int M, int N, int K,
                 Act act, const float* R) {
  std::vector<float> w(size_t(N) * size_t(std::max(K, 0)));
#pragma omp parallel for schedule(static) if (w.size() > 65536)
  for (int64_t i = 0; i < int64_t(w.size()); ++i) w[i] = half_to_float(W[i]);
  linear(X, w.data(), b, Y, M, N, K, act, R);
}

void layernorm(const float* X, const float* gamma, const float* beta, float* Y, int rows, int cols,
               float eps) {
  ref_kernels().layernorm(X, gamma, beta, Y, rows, cols, eps);
}

void attention(const float* Q, int ldq, const float* K, int ldk, const float* V, int ldv, float* O,
               int ldo, int batch, int heads, int Lq, int Lk, int dh, float scale) {
  ref_kernels().attention(Q, ldq, K, ldk, V, ldv, O, ldo, batch, heads, Lq, Lk, dh, scale);
}

void add(float* x, const float* y, int64_t n) {
#pragma omp parallel for schedule(static) if (n > 65536)
  for (int64_t i = 0; i < n; ++i) x[i] += y[i];
}

void add_row(float* X, const float* v, int rows, int cols) {
#pragma omp parallel for schedule(static) if (int64_t(rows) * cols > 65536)
  for (int r = 0; r < rows; ++r) {
    float* x = X + int64_t(r) * cols;
    for (int c = 0; c < cols; ++c) x[c] += v[c];
  }
}

void gelu(float* x, int64_t n) { ref_kernels().gelu(x, n); }

void patch_embed(const float* img, int N, int H, int Wfull, int col0, int Wc, int pad, int p,
                 const float* Wt, const float* bias, int C, float* out) {
  const int gh = (H + 2 * pad - p) / p + 1, gw = (Wc + 2 * pad - p) / p + 1;
  if (N <= 0 || gh <= 0 || gw <= 0) return;
  const int K = 3 * p * p;
  const int64_t rows = int64_t(N) * gh * gw;
  // im2col: row (n, r, c) holds the patch's (channel, ky, kx) values, the order of Wt's rows.
  std::vector<float> cols(size_t(rows) * K);
#pragma omp parallel for schedule(static) if (rows > 64)
  for (int64_t t = 0; t < rows; ++t) {
    const int n = int(t / (gh * gw)), r = int(t / gw % gh), c = int(t % gw);
    float* dst = cols.data() + t * K;
    for (int ch = 0; ch < 3; ++ch) {
      const float* plane = img + (int64_t(n) * 3 + ch) * H * Wfull;
      for (int ky = 0; ky < p; ++ky) {
        const int y = r * p + ky - pad;  // row in the sliced image
        for (int kx = 0; kx < p; ++kx) {
          const int x = c * p + kx - pad;  // column in the sliced image
          const bool inside = y >= 0 && y < H && x >= 0 && x < Wc;
          *dst++ = inside ? plane[int64_t(y) * Wfull + col0 + x] : 0.f;
        }
      }
    }
  }
  linear(cols.data(), Wt, bias, out, int(rows), C, K);
}

void rot6d_to_matrix(const float* a, float* R, int64_t n) {
  for (int64_t i = 0; i < n; ++i) {
    const float* s = a + 6 * i;
    double u[3] = {s[0], s[1], s[2]}, v[3] = {s[3], s[4], s[5]};
    const double nu = std::max(std::sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2]), 1e-12);
    double b1[3] = {u[0] / nu, u[1] / nu, u[2] / nu};
    const double d = b1[0] * v[0] + b1[1] * v[1] + b1[2] * v[2];
    double w[3] = {v[0] - d * b1[0], v[1] - d * b1[1], v[2] - d * b1[2]};
    const double nw = std::max(std::sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2]), 1e-12);
    double b2[3] = {w[0] / nw, w[1] / nw, w[2] / nw};
    double b3[3] = {b1[1] * b2[2] - b1[2] * b2[1], b1[2] * b2[0] - b1[0] * b2[2],
                    b1[0] * b2[1] - b1[1] * b2[0]};
    float* m = R + 9 * i;
    for (int r = 0; r < 3; ++r) {
      m[3 * r + 0] = float(b1[r]);
      m[3 * r + 1] = float(b2[r]);
      m[3 * r + 2] = float(b3[r]);
    }
  }
}

}  // namespace haptic::ref
