// The detector's fused-epilogue GEMM, compiled once per instruction-set level
// (detector_kernels.h): the register block is two of the level's packets wide.
#include "model/detector/cpu_pool.h"
#include "model/detector/isa/detector_kernels.h"
#include "model/detector/isa/epilogue_simd.h"
#include "model/ref/isa/isa_entry.h"

#include <algorithm>
#include <cstring>
#include <stdexcept>
#include <string>
#include <vector>

namespace haptic::detector {

namespace {

using namespace simd;
constexpr int kRows = 6;                           // rows of Y per register block
constexpr int kPanel = 2 * L;                      // columns of Y per register block
constexpr size_t kRowsPerTask = 96;                // rows of Y per pool task (16 blocks)

// R rows (R ≤ kRows) × one panel: sums over K in registers, then the epilogue and the store.
template <int R>
void block(const float* X, size_t ldx, int K, const float* Wp, float* Y, size_t ldy, int c0,
           int width, const Epilogue& e, size_t row0) {
  P acc0[R], acc1[R];
  for (int r = 0; r < R; ++r) acc0[r] = acc1[r] = ei::pset1<P>(0.f);
  for (int k = 0; k < K; ++k) {
    const P w0 = ei::ploadu<P>(Wp + size_t(k) * kPanel);
    const P w1 = ei::ploadu<P>(Wp + size_t(k) * kPanel + L);
    for (int r = 0; r < R; ++r) {
      const P xb = ei::pset1<P>(X[size_t(r) * ldx + k]);
      acc0[r] = ei::pmadd(xb, w0, acc0[r]);
      acc1[r] = ei::pmadd(xb, w1, acc1[r]);
    }
  }
  for (int r = 0; r < R; ++r) {
    float* y = Y + size_t(r) * ldy;
    const float* res = e.residual ? e.residual + (row0 + size_t(r)) * ldy : nullptr;
    if (width == kPanel) {
      ei::pstoreu(y + c0, epi_p(acc0[r], e, res, c0));
      ei::pstoreu(y + c0 + L, epi_p(acc1[r], e, res, c0 + L));
    } else {  // the last, partial panel
      alignas(64) float t[kPanel];
      ei::pstore(t, acc0[r]);
      ei::pstore(t + L, acc1[r]);
      for (int c = 0; c < width; ++c) y[c0 + c] = epi_s(t[c], e, res, c0 + c);
    }
  }
}

using BlockFn = void (*)(const float*, size_t, int, const float*, float*, size_t, int, int,
                         const Epilogue&, size_t);
constexpr BlockFn kBlocks[kRows + 1] = {nullptr, block<1>, block<2>, block<3>,
                                        block<4>, block<5>, block<6>};

// The row-block loop over M: rows(r0, r1, local) gives a pointer to rows [r0, r1) of X and
// their stride, either X itself or rows gathered into the task's own buffer `local`.
template <class Rows>
void run_tasks(size_t M, const PackedWeights& W, float* Y, const Epilogue& e, size_t local_floats,
               const Rows& rows) {
  if (W.panel != kPanel)  // packed for another level's kernels
    throw std::logic_error("gemm_epilogue: weights packed in panels of " + std::to_string(W.panel) +
                           ", the " + ref::isa_name(ref::CpuIsa::HAPTIC_ISA_ENUM) +
                           " kernels need " + std::to_string(kPanel));
  const int K = W.K, O = W.O, panels = (O + kPanel - 1) / kPanel;
  const float* Wp = W.data.data();
  const long tasks = long((M + kRowsPerTask - 1) / kRowsPerTask);
  const bool threads = double(M) * O * K > 2e5;
  parallel_for(tasks, [&](long t) {
    thread_local std::vector<float> local;  // this thread's gathered rows
    if (local.size() < local_floats) local.resize(local_floats);
    const size_t r0 = size_t(t) * kRowsPerTask, r1 = std::min(M, r0 + kRowsPerTask);
    size_t ldx = 0;
    const float* X = rows(r0, r1, local.data(), &ldx);
    for (int pn = 0; pn < panels; ++pn) {
      const int c0 = pn * kPanel, width = std::min(kPanel, O - c0);
      const float* wp = Wp + size_t(pn) * K * kPanel;
      for (size_t r = r0; r < r1; r += kRows) {
        const int R = int(std::min<size_t>(kRows, r1 - r));
        kBlocks[R](X + (r - r0) * ldx, ldx, K, wp, Y + r * size_t(O), size_t(O), c0, width, e, r);
      }
    }
  }, threads);
}

void gemm_epilogue(const float* X, size_t ldx, size_t M, const PackedWeights& W, float* Y,
                   const Epilogue& e) {
  run_tasks(M, W, Y, e, 0, [&](size_t r0, size_t, float*, size_t* ld) {
    *ld = ldx;
    return X + r0 * ldx;
  });
}

void conv_epilogue(const float* x, ref::Nhwc xs, ref::Nhwc ys, const ref::Window& win,
                   const PackedWeights& W, float* y, const Epilogue& e) {
  const auto ay = ref::tflite_axis(xs.h, win.kh, win.stride_h, win.padding);
  const auto ax = ref::tflite_axis(xs.w, win.kw, win.stride_w, win.padding);
  const size_t K = size_t(win.kh) * win.kw * xs.c;
  const size_t M = size_t(ys.n) * ys.h * ys.w;
  // Each task's patches: (ky, kx, i) fastest-last as the filter (O, KH, KW, I) stores them,
  // zeros at padded taps.
  run_tasks(M, W, y, e, kRowsPerTask * K, [&](size_t r0, size_t r1, float* col, size_t* ld) {
    *ld = K;
    for (size_t r = r0; r < r1; ++r) {
      const int ox = int(r % ys.w), oy = int(r / ys.w % ys.h), n = int(r / (size_t(ys.w) * ys.h));
      float* dst = col + (r - r0) * K;
      const int ix0 = ox * win.stride_w - ax.before;
      const bool inside_x = ix0 >= 0 && ix0 + win.kw <= xs.w;
      for (int ky = 0; ky < win.kh; ++ky) {
        const int iy = oy * win.stride_h - ay.before + ky;
        if (inside_x && iy >= 0 && iy < xs.h) {  // the patch row is contiguous in x
          const float* src = x + ((size_t(n) * xs.h + iy) * xs.w + ix0) * xs.c;
          std::copy(src, src + size_t(win.kw) * xs.c, dst);
          dst += size_t(win.kw) * xs.c;
          continue;
        }
        for (int kx = 0; kx < win.kw; ++kx, dst += xs.c) {
          const int ix = ox * win.stride_w - ax.before + kx;
          if (iy < 0 || iy >= xs.h || ix < 0 || ix >= xs.w) {
            std::fill(dst, dst + xs.c, 0.f);
            continue;
          }
          const float* src = x + ((size_t(n) * xs.h + iy) * xs.w + ix) * xs.c;
          std::copy(src, src + xs.c, dst);
        }
      }
    }
    return static_cast<const float*>(col);
  });
}

constexpr DetectorKernels kKernels{ref::CpuIsa::HAPTIC_ISA_ENUM, kPanel, gemm_epilogue,
                                   conv_epilogue, isa::depthwise_conv};

}  // namespace
}  // namespace haptic::detector

extern "C" const haptic::detector::DetectorKernels* HAPTIC_ISA_ENTRY(detector_kernels)() {
  return &haptic::detector::kKernels;
}
