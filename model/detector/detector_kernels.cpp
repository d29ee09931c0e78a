// Picks the level's table of model/detector/isa (see detector_kernels.h).
#include "model/detector/isa/detector_kernels.h"

#include <stdexcept>

namespace haptic::detector {

const DetectorKernels& detector_kernels(ref::CpuIsa isa) {
  switch (isa) {
    case ref::CpuIsa::Baseline: return *haptic_isa_baseline_detector_kernels();
#if HAPTIC_ISA_X86
    case ref::CpuIsa::Avx2: return *haptic_isa_avx2_detector_kernels();
    case ref::CpuIsa::Avx512: return *haptic_isa_avx512_detector_kernels();
#else
    default: break;
#endif
  }
  throw std::invalid_argument("detector_kernels: this build has no " + ref::isa_name(isa) +
                              " kernels");
}

const DetectorKernels& detector_kernels() {
  static const DetectorKernels& k = detector_kernels(ref::cpu_isa());
  return k;
}

}  // namespace haptic::detector
