#include "model/ref/gemm.h"

#include "model/io/array.h"
#include "model/ref/cpu_isa.h"
#include "model/ref/isa/ref_kernels.h"

#include <Eigen/Core>  // the version, for the description
#include <cblas.h>
#include <omp.h>

#include <algorithm>
#include <cctype>
#include <cstdlib>
#include <mutex>

namespace haptic::ref {

namespace {

using RowMat = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
using StrideO = Eigen::OuterStride<>;
using MapS = Eigen::Map<RowMat, 0, StrideO>;

std::string lower(std::string s) {
  for (char& c : s) c = char(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

// OpenBLAS 0.3.21's x86 kernel families that use 512-bit vectors.
bool core_has_avx512(const std::string& core) {
  const std::string c = lower(core);
  return c == "skylakex" || c == "cooperlake" || c == "sapphirerapids";
}

struct Choice {
  GemmLib lib = GemmLib::OpenBlas;
  std::string why;
};

Choice choose() {
  Choice c;
  if (const char* e = std::getenv("HAPTIC_CPU_GEMM")) {
    const std::string v = lower(e);
    if (v == "openblas") c.lib = GemmLib::OpenBlas;
    else if (v == "eigen") c.lib = GemmLib::Eigen;
    else
      throw InputError("HAPTIC_CPU_GEMM='" + std::string(e) + "': expected openblas or eigen");
    c.why = "HAPTIC_CPU_GEMM";
    return c;
  }
  const std::string core = openblas_core();
  // Eigen runs AVX-512 here; OpenBLAS with AVX2 kernels reaches about half the peak.
  if (cpu_isa() == CpuIsa::Avx512 && !core_has_avx512(core)) {
    c.lib = GemmLib::Eigen;
    c.why = "OpenBLAS uses its " + core + " kernels (OPENBLAS_CORETYPE?) on an AVX-512 CPU";
  }
  return c;
}

std::once_flag g_once;
Choice g_choice;

const Choice& choice() {
  std::call_once(g_once, [] {
    g_choice = choose();
    // One thread count for both pools, the one OMP_NUM_THREADS sets.
    openblas_set_num_threads(omp_get_max_threads());
  });
  return g_choice;
}

}  // namespace

std::string openblas_core() {
  const char* c = openblas_get_corename();
  return c ? c : "unknown";
}

GemmLib gemm_lib() { return choice().lib; }

void set_gemm_lib(GemmLib lib) {
  choice();
  g_choice.lib = lib;
  g_choice.why = "set by the caller";
}

std::string gemm_description() {
  const Choice& c = choice();
  const std::string threads = std::to_string(omp_get_max_threads()) + " threads, " +
                              isa_name(cpu_isa()) + " kernels";
  if (c.lib == GemmLib::OpenBlas) {
    std::string cfg = openblas_get_config();
    const auto sp = cfg.find(' ', cfg.find(' ') + 1);  // "OpenBLAS 0.3.21"
    return cfg.substr(0, sp) + " (" + openblas_core() + " kernels), " + threads;
  }
  return "Eigen " + std::to_string(EIGEN_WORLD_VERSION) + "." + std::to_string(EIGEN_MAJOR_VERSION) +
         " GEMM, " + threads + (c.why.empty() ? "" : " (" + c.why + ")");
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
  if (choice().lib == GemmLib::OpenBlas) {
    cblas_sgemm(CblasRowMajor, CblasNoTrans, CblasTrans, M, N, K, 1.f, X, ldx, W, ldw, beta, Y,
                ldy);
    return;
  }
  ref_kernels().gemm_nt(X, ldx, W, ldw, Y, ldy, M, N, K, beta);
}

}  // namespace haptic::ref
