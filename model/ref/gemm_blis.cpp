// BLIS, opened at run time: its library exports the same BLAS names as OpenBLAS (sgemm_,
// cblas_sgemm), so linking both would let the link order decide whose product runs. Opened
// RTLD_LOCAL, only its own bli_* entry points are looked up, and a machine without it simply
// has one GEMM fewer to choose from. Debian's OpenMP build comes first: it threads on the
// process's one OpenMP pool.
#include "model/ref/gemm_backends.h"

#include <dlfcn.h>
#include <omp.h>

#include <cstdint>
#include <mutex>

namespace haptic::ref {

namespace {

// BLIS 0.9's typed API (blis.h, BLISTypedAPI.md): dim_t and inc_t are 64-bit, trans_t 0 is
// BLIS_NO_TRANSPOSE, and every matrix carries a row and a column stride.
using dim_t = int64_t;
using inc_t = int64_t;
constexpr int kNoTranspose = 0;
using SgemmFn = void (*)(int, int, dim_t, dim_t, dim_t, const float*, const float*, inc_t, inc_t,
                         const float*, inc_t, inc_t, const float*, float*, inc_t, inc_t);
using SetThreadsFn = void (*)(dim_t);
using VersionFn = const char* (*)();
using ArchIdFn = int (*)();
using ArchStringFn = const char* (*)(int);

struct Blis {
  SgemmFn sgemm = nullptr;
  std::string version, missing;
};

const Blis& blis() {
  static const Blis b = [] {
    Blis r;
    void* h = nullptr;
#ifdef HAPTIC_LIBRARY_ARCH
    h = dlopen("/usr/lib/" HAPTIC_LIBRARY_ARCH "/blis-openmp/libblis.so.4", RTLD_NOW | RTLD_LOCAL);
#endif
    if (!h) h = dlopen("libblis.so.4", RTLD_NOW | RTLD_LOCAL);
    if (!h) {
      r.missing = "libblis.so.4 not found (Debian: libblis4-openmp)";
      return r;
    }
    auto sym = [&](const char* name) { return dlsym(h, name); };
    auto sgemm = reinterpret_cast<SgemmFn>(sym("bli_sgemm"));
    auto threads = reinterpret_cast<SetThreadsFn>(sym("bli_thread_set_num_threads"));
    auto version = reinterpret_cast<VersionFn>(sym("bli_info_get_version_str"));
    auto arch_id = reinterpret_cast<ArchIdFn>(sym("bli_arch_query_id"));
    auto arch_str = reinterpret_cast<ArchStringFn>(sym("bli_arch_string"));
    if (!sgemm || !threads || !version) {
      r.missing = "libblis.so.4 lacks bli_sgemm, bli_thread_set_num_threads or "
                  "bli_info_get_version_str";
      return r;
    }
    threads(omp_get_max_threads());
    r.sgemm = sgemm;
    r.version = std::string("BLIS ") + version();
    if (arch_id && arch_str) r.version += std::string(" (") + arch_str(arch_id()) + " kernels)";
    return r;
  }();
  return b;
}

}  // namespace

bool blis_available() { return blis().sgemm != nullptr; }

std::string blis_version() { return blis_available() ? blis().version : blis().missing; }

void gemm_nt_blis(const float* X, int ldx, const float* W, int ldw, float* Y, int ldy, int M, int N,
                  int K, float beta) {
  const float one = 1.f;
  // Wᵀ as a K x N matrix: element (k, n) is W[n * ldw + k], row stride 1, column stride ldw.
  blis().sgemm(kNoTranspose, kNoTranspose, M, N, K, &one, X, ldx, 1, W, 1, ldw, &beta, Y, ldy, 1);
}

}  // namespace haptic::ref
