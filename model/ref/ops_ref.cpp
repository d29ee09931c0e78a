#include "model/ref/ops_ref.h"

#include "model/io/array.h"

#include "model/ref/gemm.h"

#include <Eigen/Core>
#include <unsupported/Eigen/SpecialFunctions>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

namespace haptic::ref {

namespace {

using RowMat = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
using MapC = Eigen::Map<const RowMat>;
using Map = Eigen::Map<RowMat>;
using StrideO = Eigen::OuterStride<>;
using MapCS = Eigen::Map<const RowMat, 0, StrideO>;
using MapS = Eigen::Map<RowMat, 0, StrideO>;

using ArrC = Eigen::Map<const Eigen::ArrayXf>;
using Arr = Eigen::Map<Eigen::ArrayXf>;

// The exact-erf GELU, vectorised: Eigen's erf is a rational fit accurate to a few ulp (the
// same kind of fit PyTorch's vectorised CPU GELU uses).
inline void gelu_row(float* y, int n) {
  Arr v(y, n);
  v = 0.5f * v * (1.f + (v * 0.70710678118654752f).erf());
}

// Element-wise passes go parallel only where the work outweighs waking the threads.
inline bool worth_threads(int64_t elems) { return elems > 65536; }

// Bias, activation and residual in one pass over Y after the GEMM wrote X·Wᵀ there.
void epilogue(float* Y, const float* b, int M, int N, Act act, const float* R) {
#pragma omp parallel for schedule(static) if (worth_threads(int64_t(M) * N))
  for (int m = 0; m < M; ++m) {
    float* y = Y + int64_t(m) * N;
    Arr v(y, N);
    if (b) v += ArrC(b, N);
    if (act == Act::Gelu) gelu_row(y, N);
    if (R) v += ArrC(R + int64_t(m) * N, N);
  }
}

// Y = R + b (either may be null, not both), so a GEMM with beta = 1 lands the product on
// the residual and the bias.
void seed_residual(float* Y, const float* R, const float* b, int M, int N) {
#pragma omp parallel for schedule(static) if (worth_threads(int64_t(M) * N))
  for (int m = 0; m < M; ++m) {
    Arr y(Y + int64_t(m) * N, N);
    if (!R) y = ArrC(b, N);
    else if (R != Y) y = ArrC(R + int64_t(m) * N, N);
    if (R && b) y += ArrC(b, N);
  }
}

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

}  // namespace

void linear(const float* X, const float* W, const float* b, float* Y, int M, int N, int K, Act act,
            const float* R) {
  if (M <= 0 || N <= 0) return;
  if (act == Act::None && (R || b)) {
    // Residual and bias first, then the product accumulates onto them: one pass, no temporary,
    // and Y may alias R.
    seed_residual(Y, R, b, M, N);
    gemm_nt(X, K, W, K, Y, N, M, N, K, 1.f);
    return;
  }
  if (R == Y && R) {
    // GELU before the residual needs the product apart from R.
    float* g = scratch(size_t(M) * N);
    gemm_nt(X, K, W, K, g, N, M, N, K, 0.f);
#pragma omp parallel for schedule(static) if (worth_threads(int64_t(M) * N))
    for (int m = 0; m < M; ++m) {
      float* gm = g + int64_t(m) * N;
      Arr v(gm, N);
      if (b) v += ArrC(b, N);
      gelu_row(gm, N);
      Arr(Y + int64_t(m) * N, N) += v;
    }
    return;
  }
  gemm_nt(X, K, W, K, Y, N, M, N, K, 0.f);
  if (b || act != Act::None || R) epilogue(Y, b, M, N, act, R);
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
  if (cols <= 0) return;
#pragma omp parallel for schedule(static) if (worth_threads(int64_t(rows) * cols))
  for (int r = 0; r < rows; ++r) {
    ArrC x(X + int64_t(r) * cols, cols);
    Arr y(Y + int64_t(r) * cols, cols);
    // Mean and centring in double (rows with a large common offset stay exact), two passes,
    // both vectorised.
    const double mean = x.cast<double>().sum() / cols;
    const double var = (x.cast<double>() - mean).square().sum() / cols;
    const double inv = 1.0 / std::sqrt(var + double(eps));
    y = ((x.cast<double>() - mean) * inv).cast<float>();
    if (gamma) y *= ArrC(gamma, cols);
    if (beta) y += ArrC(beta, cols);
  }
}

void attention(const float* Q, int ldq, const float* K, int ldk, const float* V, int ldv, float* O,
               int ldo, int batch, int heads, int Lq, int Lk, int dh, float scale) {
  if (batch <= 0 || heads <= 0 || Lq <= 0 || dh <= 0) return;
  const int jobs = batch * heads;
  // One (sequence, head) per job; Eigen's own threading stays off inside the parallel region.
#pragma omp parallel for schedule(dynamic) if (jobs > 1 && int64_t(Lq) * Lk * dh > 4096)
  for (int job = 0; job < jobs; ++job) {
    const int s = job / heads, h = job % heads;
    MapS o(O + int64_t(s) * Lq * ldo + int64_t(h) * dh, Lq, dh, StrideO(ldo));
    if (Lk <= 0) {
      o.setZero();
      continue;
    }
    MapCS q(Q + int64_t(s) * Lq * ldq + int64_t(h) * dh, Lq, dh, StrideO(ldq));
    MapCS k(K + int64_t(s) * Lk * ldk + int64_t(h) * dh, Lk, dh, StrideO(ldk));
    MapCS v(V + int64_t(s) * Lk * ldv + int64_t(h) * dh, Lk, dh, StrideO(ldv));
    Map p(scratch(size_t(Lq) * Lk), Lq, Lk);
    p.noalias() = (q * scale) * k.transpose();
    for (int i = 0; i < Lq; ++i) {
      Arr row(p.data() + int64_t(i) * Lk, Lk);
      row = (row - row.maxCoeff()).exp();
      row *= 1.f / row.sum();
    }
    o.noalias() = p * v;
  }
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

void gelu(float* x, int64_t n) {
  const int64_t chunk = 4096;
#pragma omp parallel for schedule(static) if (worth_threads(n))
  for (int64_t i = 0; i < n; i += chunk) gelu_row(x + i, int(std::min(chunk, n - i)));
}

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
