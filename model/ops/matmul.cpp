#include "model/ops/ops.h"

#include "model/ops/kernel_self_check.h"

#include <stdexcept>

namespace haptic::ops {

namespace {
struct MatmulPush {
  uint32_t M, N, K, x_off, w_off, y_off, r_off, ldx, ldy;
};

// A shader, its specialisation (local size, register block) and the Y tile of one workgroup.
struct Plan {
  const char* shader;
  uint32_t lx, ly, tm, tn;
  uint32_t cols_per_group, rows_per_group;
  bool texels = false;  // X and W bound as texel buffers (matmul_lp)
};

// kernels/matmul_lp.comp reads X and W as vec4 texels along K.
bool lanes_fit(const Gpu& g, const Linear& a, uint32_t ldx) {
  return a.K % 4 == 0 && ldx % 4 == 0 && a.x_off % 4 == 0 && g.texels_fit(a.x, 16) &&
         g.texels_fit(a.w, a.w_f16 ? 8 : 16);
}

Plan plan(const Gpu& g, const Linear& a, uint32_t ldx) {
  const MatmulKernel k = matmul_family(g.ctx.info(), a.kernel, a.w_f16);
  if (k == MatmulKernel::Coop) return {"matmul_coop", 128, 1, 0, 0, 64, 64};
  if (k == MatmulKernel::Lanes && lanes_fit(g, a, ldx)) {
    // Lavapipe pays per element loaded into a lane, so the register block is as large as pays
    // (measured on the ViT shapes: 4×4 12 %, 8×8 19 %, 16×16 29 %, 24×16 and 32×16 fall
    // back to 22 % and 16 % of the FMA-peak shader as spills grow). A few rows (the decoder's
    // per-frame tokens) take a block of their own height and 16 columns: each W load then
    // serves all the rows, and per 4 k an invocation loads TM + 16 vec4s for 64·TM FMAs
    // (8 columns: TM + 8 for 32·TM). Measured at M = 8 on lavapipe under load 10-14, best of 9
    // runs: 8x512x1024 8.6 -> 7.4 ms, 8x1024x512 23 -> 6.7 ms, 8x1024x1024 52 -> 33 ms; 24
    // columns is no better.
    //
    // With X and W read as texel buffers (10x cheaper loads, kernels/matmul_lp.comp) the same
    // run at 4 ViT images, lavapipe peak 111 GFLOP/s: 16×16 blocks 21-30 % (4.5 % before),
    // 8×8 17-23 %; at M = 8, 8 columns 12-18 %, 16 columns 8-13 % (their 128 sums spill).
    uint32_t tm = 16, tn = 16;
    if (a.M <= 8) {
      tm = a.M <= 1 ? 1 : a.M <= 2 ? 2 : a.M <= 4 ? 4 : 8;
      tn = 8;
    }
    return {a.w_f16 ? "matmul_lp_f16w" : "matmul_lp", 8, 1, tm, tn, 8 * tn, tm, true};
  }
  // The tiled kernel's fixed 16×16 workgroup, where the device allows 256 invocations (the
  // spec's minimum is 128); the generic kernel's 64 fit everywhere.
  if (k == MatmulKernel::Tiled && g.ctx.limits().maxComputeWorkGroupInvocations >= 256) return {a.w_f16 ? "matmul_tiled_f16w" : "matmul_tiled", 16, 16, 4, 4, 64, 64};
  // Rows of a few tokens want one row per invocation and wide workgroups along N; many rows
  // want square 4×4 register blocks.
  const bool thin = a.M <= 8;
  const uint32_t lx = thin ? 64 : 8, ly = thin ? 1 : 8, tm = thin ? 1 : 4, tn = 4;
  return {a.w_f16 ? "matmul_f16w" : "matmul", lx, ly, tm, tn, lx * tn, ly * tm};
}
}  // namespace

MatmulKernel matmul_family(const hvk::DeviceInfo& d, MatmulKernel requested, bool w_f16) {
  const bool coop = w_f16 && d.coop_matmul_f16;
  switch (requested) {
    case MatmulKernel::Auto:  // what the device's self-check let through, where it ran
      return checked_matmul(d, w_f16, coop ? MatmulKernel::Coop
                                           : d.cpu_kernels ? MatmulKernel::Lanes : MatmulKernel::Tiled);
    case MatmulKernel::Coop:
      return coop ? MatmulKernel::Coop : MatmulKernel::Tiled;
    default:
      return requested;
  }
}

void linear(Gpu& g, const Linear& a, const char* label) {
  if (a.M <= 0 || a.N <= 0 || a.K <= 0) throw std::invalid_argument("linear: empty shape");
  const uint32_t ldx = a.ldx ? a.ldx : a.K, ldy = a.ldy ? a.ldy : a.N;
  const bool bias = static_cast<bool>(a.b), res = static_cast<bool>(a.r);
  const Plan pl = plan(g, a, ldx);
  const bool texels = pl.texels;
  const hvk::Pipeline& p =
      g.pipeline(pl.shader, 5, sizeof(MatmulPush),
                 {pl.lx, pl.ly, pl.tm, pl.tn, bias ? 1u : 0u, a.act == ref::Act::Gelu ? 1u : 0u, res ? 1u : 0u},
                 texels ? 0b11u : 0u);
  MatmulPush push{static_cast<uint32_t>(a.M), static_cast<uint32_t>(a.N), static_cast<uint32_t>(a.K),
                  a.x_off, 0, a.y_off, a.r_off, ldx, ldy};
  uint32_t gx = (a.N + pl.cols_per_group - 1) / pl.cols_per_group;
  uint32_t gy = (a.M + pl.rows_per_group - 1) / pl.rows_per_group;
  const hvk::Binding x = texels ? hvk::in_texels(a.x, VK_FORMAT_R32G32B32A32_SFLOAT) : hvk::in(a.x);
  const hvk::Binding w = !texels   ? hvk::in(a.w)
                         : a.w_f16 ? hvk::in_texels(a.w, VK_FORMAT_R16G16B16A16_SFLOAT)
                                   : hvk::in_texels(a.w, VK_FORMAT_R32G32B32A32_SFLOAT);
  g.rec.dispatch(p, {x, w, hvk::in(bias ? a.b : g.dummy),
                     hvk::in(res ? a.r : g.dummy), hvk::out(a.y)},
                 &push, sizeof(push), gx, gy, 1, label);
}

}  // namespace haptic::ops
