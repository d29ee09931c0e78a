// The CPU reference path's vectorised kernels, compiled once per instruction-set level
// (ref_kernels.h): HAPTIC_ISA names the level, HAPTIC_ISA_ENUM its CpuIsa.
#include "model/ref/isa/isa_entry.h"
#include "model/ref/isa/ref_kernels.h"

#include <Eigen/Core>
#include <unsupported/Eigen/SpecialFunctions>

#include <algorithm>
#include <cmath>
#include <cstdint>

namespace haptic::ref {
namespace {

using RowMat = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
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

void gemm_nt(const float* X, int ldx, const float* W, int ldw, float* Y, int ldy, int M, int N,
             int K, float beta) {
  MapS y(Y, M, N, StrideO(ldy));
  MapCS x(X, M, K, StrideO(ldx)), w(W, N, K, StrideO(ldw));
  if (beta == 0.f) y.noalias() = x * w.transpose();
  else {
    if (beta != 1.f) y *= beta;
    y.noalias() += x * w.transpose();
  }
}

void bias_act_residual(float* Y, const float* b, int M, int N, Act act, const float* R) {
#pragma omp parallel for schedule(static) if (worth_threads(int64_t(M) * N))
  for (int m = 0; m < M; ++m) {
    float* y = Y + int64_t(m) * N;
    Arr v(y, N);
    if (b) v += ArrC(b, N);
    if (act == Act::Gelu) gelu_row(y, N);
    if (R) v += ArrC(R + int64_t(m) * N, N);
  }
}

void seed_residual(float* Y, const float* R, const float* b, int M, int N) {
#pragma omp parallel for schedule(static) if (worth_threads(int64_t(M) * N))
  for (int m = 0; m < M; ++m) {
    Arr y(Y + int64_t(m) * N, N);
    if (!R) y = ArrC(b, N);
    else if (R != Y) y = ArrC(R + int64_t(m) * N, N);
    if (R && b) y += ArrC(b, N);
  }
}

void add_bias_gelu(float* G, const float* b, float* Y, int M, int N) {
#pragma omp parallel for schedule(static) if (worth_threads(int64_t(M) * N))
  for (int m = 0; m < M; ++m) {
    float* gm = G + int64_t(m) * N;
    Arr v(gm, N);
    if (b) v += ArrC(b, N);
    gelu_row(gm, N);
    Arr(Y + int64_t(m) * N, N) += v;
  }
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
  // Threads only for a million multiply-adds or more: the decoder's (64 jobs of 1 x 192 x 64)
  // take ~0.2 ms on one thread, and a parallel region on a busy machine can wait out a
  // scheduler slice (4-8 ms; see gemm_backends.h).
#pragma omp parallel for schedule(dynamic) if (jobs > 1 && int64_t(jobs) * Lq * Lk * dh >= (1 << 20))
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

void gelu(float* x, int64_t n) {
  const int64_t chunk = 4096;
#pragma omp parallel for schedule(static) if (worth_threads(n))
  for (int64_t i = 0; i < n; i += chunk) gelu_row(x + i, int(std::min(chunk, n - i)));
}

// Constant-initialised: the unit must run no code before it is chosen.
constexpr RefKernels kKernels{CpuIsa::HAPTIC_ISA_ENUM, gemm_nt, bias_act_residual, seed_residual,
                              add_bias_gelu, layernorm, attention, gelu};

}  // namespace
}  // namespace haptic::ref

extern "C" const haptic::ref::RefKernels* HAPTIC_ISA_ENTRY(ref_kernels)() {
  return &haptic::ref::kKernels;
}
