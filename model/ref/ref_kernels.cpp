// Picks the level's table of model/ref/isa (see ref_kernels.h).
#include "model/ref/isa/ref_kernels.h"

#include <stdexcept>

namespace haptic::ref {

const RefKernels& ref_kernels(CpuIsa isa) {
  switch (isa) {
    case CpuIsa::Baseline: return *haptic_isa_baseline_ref_kernels();
#if HAPTIC_ISA_X86
    case CpuIsa::Avx2: return *haptic_isa_avx2_ref_kernels();
    case CpuIsa::Avx512: return *haptic_isa_avx512_ref_kernels();
#else
    default: break;
#endif
  }
  throw std::invalid_argument("ref_kernels: this build has no " + isa_name(isa) + " kernels");
}

const RefKernels& ref_kernels() {
  static const RefKernels& k = ref_kernels(cpu_isa());
  return k;
}

}  // namespace haptic::ref
