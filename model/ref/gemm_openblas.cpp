// OpenBLAS driven by the CPU path's own OpenMP team: each thread runs a single-threaded
// OpenBLAS product on its block of the output. OpenBLAS's own thread pool stays asleep, so the
// process has one pool: with both, OpenBLAS's threads spin (sched_yield) through every OpenMP
// pass and OpenMP's through every product, ~6 % of a window on 2 cores (perf, issue 17).
#include "model/ref/gemm_backends.h"

#include <cblas.h>
#include <omp.h>

#include <mutex>

namespace haptic::ref {

namespace {

struct Grid {
  int tm = 1, tn = 1;
};

// tm x tn = T blocks; each thread packs its rows of X and its rows of W, so the grid that packs
// the least is the one with the smallest (M / tm + N / tn).
Grid choose_grid(int T, int M, int N) {
  Grid best;
  double best_cost = 1e300;
  for (int tm = 1; tm <= T; ++tm) {
    if (T % tm) continue;
    const int tn = T / tm;
    if (tm > (M + 7) / 8 || tn > (N + 15) / 16) continue;  // blocks of at least 8 rows, 16 columns
    const double cost = double(M) / tm + double(N) / tn;
    if (cost < best_cost) best_cost = cost, best = {tm, tn};
  }
  return best;
}

void call(const float* X, int ldx, const float* W, int ldw, float* Y, int ldy, int M, int N, int K,
          float beta) {
  cblas_sgemm(CblasRowMajor, CblasNoTrans, CblasTrans, M, N, K, 1.f, X, ldx, W, ldw, beta, Y, ldy);
}

}  // namespace

std::string openblas_core() {
  const char* c = openblas_get_corename();
  return c ? c : "unknown";
}

void gemm_nt_openblas(const float* X, int ldx, const float* W, int ldw, float* Y, int ldy, int M,
                      int N, int K, float beta) {
  static std::once_flag once;
  std::call_once(once, [] { openblas_set_num_threads(1); });
  const int T = omp_in_parallel() ? 1 : omp_get_max_threads();
  const Grid g = choose_grid(T, M, N);  // one thread: 1 x 1
  if (g.tm * g.tn == 1) return call(X, ldx, W, ldw, Y, ldy, M, N, K, beta);
#pragma omp parallel for schedule(static) num_threads(g.tm * g.tn)
  for (int t = 0; t < g.tm * g.tn; ++t) {
    const int i = t / g.tn, j = t % g.tn;
    const int m0 = int(int64_t(M) * i / g.tm), m1 = int(int64_t(M) * (i + 1) / g.tm);
    // Column blocks on multiples of 16, the width of the wide kernels' panels.
    auto col = [&](int b) { return b == g.tn ? N : int(int64_t(N) * b / g.tn) / 16 * 16; };
    const int n0 = col(j), n1 = col(j + 1);
    if (m1 > m0 && n1 > n0)
      call(X + int64_t(m0) * ldx, ldx, W + int64_t(n0) * ldw, ldw, Y + int64_t(m0) * ldy + n0, ldy,
           m1 - m0, n1 - n0, K, beta);
  }
}

}  // namespace haptic::ref
