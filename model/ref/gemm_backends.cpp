#include "model/ref/gemm_backends.h"

#include "model/ref/isa/ref_kernels.h"

#include <Eigen/Core>  // the version, for the description
#include <cblas.h>
#include <omp.h>

#include <optional>

namespace haptic::ref {

const char* gemm_backend_name(GemmBackend b) {
  switch (b) {
    case GemmBackend::OpenBlas: return "openblas";
    case GemmBackend::Blis: return "blis";
    case GemmBackend::OneDnn: return "onednn";
    case GemmBackend::Eigen: return "eigen";
  }
  return "?";
}

bool gemm_backend_from_name(const std::string& name, GemmBackend& b) {
  for (GemmBackend c : kAllGemmBackends)
    if (name == gemm_backend_name(c)) {
      b = c;
      return true;
    }
  return false;
}

bool gemm_backend_available(GemmBackend b) { return b != GemmBackend::Blis || blis_available(); }

std::string gemm_backend_version(GemmBackend b) {
  switch (b) {
    case GemmBackend::OpenBlas: {
      const std::string cfg = openblas_get_config();
      const auto sp = cfg.find(' ', cfg.find(' ') + 1);  // "OpenBLAS 0.3.21"
      return cfg.substr(0, sp) + " (" + openblas_core() + " kernels)";
    }
    case GemmBackend::Blis: return blis_version();
    case GemmBackend::OneDnn: return onednn_version();
    case GemmBackend::Eigen:
      return "Eigen " + std::to_string(EIGEN_WORLD_VERSION) + "." +
             std::to_string(EIGEN_MAJOR_VERSION) + " (" + isa_name(ref_kernels().isa) + ")";
  }
  return "?";
}

bool gemm_backend_runs(GemmBackend b, bool serial) {
  return gemm_backend_available(b) && (b != GemmBackend::Blis || !serial);
}

OneOmpThread::OneOmpThread() : was(omp_get_max_threads()) { omp_set_num_threads(1); }
OneOmpThread::~OneOmpThread() { omp_set_num_threads(was); }

void gemm_nt_on(GemmBackend b, bool serial, const float* X, int ldx, const float* W, int ldw,
                float* Y, int ldy, int M, int N, int K, float beta) {
  std::optional<OneOmpThread> one;
  if (serial) one.emplace();
  switch (b) {
    case GemmBackend::OpenBlas: return gemm_nt_openblas(X, ldx, W, ldw, Y, ldy, M, N, K, beta);
    case GemmBackend::Blis: return gemm_nt_blis(X, ldx, W, ldw, Y, ldy, M, N, K, beta);
    case GemmBackend::OneDnn: return gemm_nt_onednn(X, ldx, W, ldw, Y, ldy, M, N, K, beta);
    case GemmBackend::Eigen: return ref_kernels().gemm_nt(X, ldx, W, ldw, Y, ldy, M, N, K, beta);
  }
}

}  // namespace haptic::ref
