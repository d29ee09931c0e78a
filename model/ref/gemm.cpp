#include "model/ref/gemm.h"

#include "model/io/array.h"
#include "model/ref/cpu_isa.h"
#include "model/ref/gemm_table.h"

#include <Eigen/Core>
#include <omp.h>

#include <cstdlib>

namespace haptic::ref {

namespace {

using RowMat = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
using StrideO = Eigen::OuterStride<>;
using MapS = Eigen::Map<RowMat, 0, StrideO>;

std::optional<GemmBackend> read_forced() {
  const char* e = std::getenv("HAPTIC_CPU_GEMM");
  if (!e || !*e || std::string(e) == "auto") return std::nullopt;
  GemmBackend b;
  if (!gemm_backend_from_name(e, b))
    throw InputError("HAPTIC_CPU_GEMM='" + std::string(e) +
                     "': expected auto, openblas, blis, onednn or eigen");
  if (!gemm_backend_available(b))
    throw InputError("HAPTIC_CPU_GEMM='" + std::string(e) + "': " + gemm_backend_version(b));
  return b;
}

}  // namespace

std::optional<GemmBackend> forced_gemm_backend() {
  static const std::optional<GemmBackend> f = read_forced();
  return f;
}

GemmBackend gemm_backend_for(int M, int N, int K) {
  if (const auto f = forced_gemm_backend()) return *f;
  return GemmTable::instance().pick(M, N, K);
}

std::string gemm_description() {
  const std::string tail = ", " + std::to_string(omp_get_max_threads()) + " threads, " +
                           isa_name(cpu_isa()) + " kernels";
  if (const auto f = forced_gemm_backend())
    return gemm_backend_version(*f) + " (HAPTIC_CPU_GEMM)" + tail;
  std::string libs;
  for (GemmBackend b : kAllGemmBackends)
    if (gemm_backend_available(b)) libs += (libs.empty() ? "" : ", ") + gemm_backend_version(b);
  return "GEMM per shape from " + libs + tail;
}

void gemm_nt(const float* X, int ldx, const float* W, int ldw, float* Y, int ldy, int M, int N,
             int K, float beta) {
  if (M <= 0 || N <= 0) return;
  if (K <= 0) {  // an empty sum; BLAS would reject the leading dimensions
    MapS y(Y, M, N, StrideO(ldy));
    if (beta == 0.f) y.setZero();
    else y *= beta;
    return;
  }
  GemmBackend b = gemm_backend_for(M, N, K);
  const bool serial = gemm_runs_serial(M, N, K);
  if (!gemm_backend_runs(b, serial)) b = GemmBackend::OpenBlas;  // BLIS forced on a small one
  gemm_nt_on(b, serial, X, ldx, W, ldw, Y, ldy, M, N, K, beta);
}

}  // namespace haptic::ref
