#pragma once
// The detector CPU path's kernels (the fused-epilogue GEMM and convolution, the depthwise
// convolution) as one table per instruction-set level, built and chosen as the reference
// path's (model/ref/isa/ref_kernels.h): each isa/*.cpp here is compiled once per level and
// exports only haptic_isa_<level>_detector_kernels().
#include "model/detector/gemm_epilogue.h"
#include "model/ref/conv_ref.h"
#include "model/ref/cpu_isa.h"

#include <cstddef>

namespace haptic::detector {

struct DetectorKernels {
  ref::CpuIsa isa;
  int panel;  // the GEMM's column panel (two packets): pack_weights packs W for it
  void (*gemm_epilogue)(const float* X, size_t ldx, size_t M, const PackedWeights& W, float* Y,
                        const Epilogue& e);
  void (*conv_epilogue)(const float* x, ref::Nhwc xs, ref::Nhwc ys, const ref::Window& win,
                        const PackedWeights& W, float* y, const Epilogue& e);
  void (*depthwise_conv)(const float* x, ref::Nhwc xs, const float* w, ref::Nhwc ys,
                         const ref::Window& win, float* y, const Epilogue& e);
};

// The table of the level in use (ref::cpu_isa()), and of one level (std::invalid_argument for a
// level this build lacks).
const DetectorKernels& detector_kernels();
const DetectorKernels& detector_kernels(ref::CpuIsa isa);

namespace isa {
// Defined in isa/depthwise_kernels.cpp of the same level (a name local to the level's unit).
void depthwise_conv(const float* x, ref::Nhwc xs, const float* w, ref::Nhwc ys,
                    const ref::Window& win, float* y, const Epilogue& e);
}  // namespace isa

}  // namespace haptic::detector

extern "C" {
const haptic::detector::DetectorKernels* haptic_isa_baseline_detector_kernels();
const haptic::detector::DetectorKernels* haptic_isa_avx2_detector_kernels();
const haptic::detector::DetectorKernels* haptic_isa_avx512_detector_kernels();
}
