#include "model/ref/ops_ref.h"

#include "model/io/array.h"

#include <Eigen/Core>

#include <algorithm>
#include <cmath>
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

inline float gelu1(float x) { return 0.5f * x * (1.f + std::erf(x * 0.70710678118654752f)); }

// Bias, activation and residual after the GEMM has written X·Wᵀ into Y (Y may alias R only when
// the GEMM result lives elsewhere; see linear()).
void epilogue(const float* G, const float* b, float* Y, int M, int N, Act act, const float* R) {
#pragma omp parallel for schedule(static) if (int64_t(M) * N > 65536)
  for (int m = 0; m < M; ++m) {
    const float* g = G + int64_t(m) * N;
    float* y = Y + int64_t(m) * N;
    const float* r = R ? R + int64_t(m) * N : nullptr;
    for (int n = 0; n < N; ++n) {
      float v = g[n] + (b ? b[n] : 0.f);
      if (act == Act::Gelu) v = gelu1(v);
      y[n] = r ? v + r[n] : v;
    }
  }
}

}  // namespace

void linear(const float* X, const float* W, const float* b, float* Y, int M, int N, int K, Act act,
            const float* R) {
  if (M <= 0 || N <= 0) return;
  Map y(Y, M, N);
  if (K <= 0) {
    const RowMat zero = RowMat::Zero(M, N);  // an empty sum; bias, act and residual still apply
    epilogue(zero.data(), b, Y, M, N, act, R);
    return;
  }
  if (R && act == Act::None) {
    // The residual can be the GEMM's accumulator: no temporary, and Y may alias R.
    if (R != Y) y = MapC(R, M, N);
    y.noalias() += MapC(X, M, K) * MapC(W, N, K).transpose();
    if (b) y.rowwise() += Eigen::Map<const Eigen::RowVectorXf>(b, N);
    return;
  } else if (R == Y) {
    // GELU before the residual needs the GEMM result apart from R.
    RowMat g(M, N);
    g.noalias() = MapC(X, M, K) * MapC(W, N, K).transpose();
    epilogue(g.data(), b, Y, M, N, act, R);
    return;
  } else {
    y.noalias() = MapC(X, M, K) * MapC(W, N, K).transpose();
  }
  if (b || act != Act::None || R) epilogue(Y, b, Y, M, N, act, R);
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
#pragma omp parallel for schedule(static) if (int64_t(rows) * cols > 65536)
  for (int r = 0; r < rows; ++r) {
    const float* x = X + int64_t(r) * cols;
    float* y = Y + int64_t(r) * cols;
    double mean = 0;
    for (int c = 0; c < cols; ++c) mean += x[c];
    mean /= cols;
    double var = 0;
    for (int c = 0; c < cols; ++c) {
      double d = x[c] - mean;
      var += d * d;
    }
    var /= cols;
    const double inv = 1.0 / std::sqrt(var + double(eps));
    for (int c = 0; c < cols; ++c)
      y[c] = float((x[c] - mean) * inv) * (gamma ? gamma[c] : 1.f) + (beta ? beta[c] : 0.f);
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
    RowMat p(Lq, Lk);
    p.noalias() = q * k.transpose();
    for (int i = 0; i < Lq; ++i) {
      float* row = p.data() + int64_t(i) * Lk;
      float mx = -std::numeric_limits<float>::infinity();
      for (int j = 0; j < Lk; ++j) mx = std::max(mx, row[j] * scale);
      double sum = 0;
      for (int j = 0; j < Lk; ++j) {
        const float e = std::exp(row[j] * scale - mx);
        row[j] = e;
        sum += e;
      }
      const float inv = float(1.0 / sum);
      for (int j = 0; j < Lk; ++j) row[j] *= inv;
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
#pragma omp parallel for schedule(static) if (n > 65536)
  for (int64_t i = 0; i < n; ++i) x[i] = gelu1(x[i]);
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
