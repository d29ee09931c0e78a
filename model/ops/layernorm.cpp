#include "model/ops/ops.h"

#include "model/ops/kernel_self_check.h"

#include <cstdlib>
#include <initializer_list>
#include <string>

namespace haptic::ops {

namespace {
struct LnPush {
  uint32_t rows, cols;
  float eps;
  uint32_t x_off, y_off, ldx, ldy;
};
}  // namespace

void layernorm(Gpu& g, const Slice& x, const Slice& gamma, const Slice& beta, const Slice& y,
               int rows, int cols, float eps, uint32_t x_off, uint32_t y_off, uint32_t ldx,
               uint32_t ldy, const char* label) {
  LnPush push{static_cast<uint32_t>(rows), static_cast<uint32_t>(cols), eps, x_off, y_off,
              ldx ? ldx : static_cast<uint32_t>(cols), ldy ? ldy : static_cast<uint32_t>(cols)};
  const std::initializer_list<hvk::Binding> b = {hvk::in(x), hvk::in(gamma), hvk::in(beta), hvk::out(y)};
  constexpr VkFormat kVec4 = VK_FORMAT_R32G32B32A32_SFLOAT;
  // CPU devices (lavapipe): a subgroup per few rows, the row in registers, vec4 loads, no
  // barriers (kernels/layernorm_rows.comp), where every offset and stride allows vec4s.
  // HAPTIC_LAYERNORM_KERNEL=generic|rows forces one, for benchmarks comparing them.
  constexpr uint32_t kLanes = 8, kRowsPerGroup = 16, kVec4PerLane = 64;
  const uint32_t nv = (static_cast<uint32_t>(cols) / 4 + kLanes - 1) / kLanes;
  const bool fits = cols % 4 == 0 && push.ldx % 4 == 0 && push.ldy % 4 == 0 && x_off % 4 == 0 &&
                    y_off % 4 == 0 && nv <= kVec4PerLane && g.ctx.info().subgroup_size >= kLanes &&
                    g.ctx.info().subgroup_arithmetic &&
                    g.texels_fit(x, 16) && g.texels_fit(gamma, 16) && g.texels_fit(beta, 16);
  const char* force = std::getenv("HAPTIC_LAYERNORM_KERNEL");
  // Unforced: what the device's self-check let through, where it ran.
  const bool by_rows = force ? std::string(force) == "rows"
                             : checked_layernorm_rows(g.ctx.info(), g.ctx.info().cpu_kernels);
  if (by_rows && fits) {
    // 8 lanes: one AVX2 vector, and the workgroup is one subgroup wherever it is 8 or more.
    // X, gamma and beta as texel buffers (kernels/layernorm_rows.comp).
    const hvk::Pipeline& p = g.pipeline("layernorm_rows", 4, sizeof(LnPush),
                                        {kLanes, kVec4PerLane, kRowsPerGroup}, 0b0111u);
    g.dispatch_1d(p, {hvk::in_texels(x, kVec4), hvk::in_texels(gamma, kVec4), hvk::in_texels(beta, kVec4), hvk::out(y)},
                  &push, sizeof(push), (uint64_t(rows) + kRowsPerGroup - 1) / kRowsPerGroup, 1, label);
    return;
  }
  // A workgroup per row; 256 lanes is enough for 1280 columns and small rows waste little.
  uint32_t local = g.local_1d(cols >= 256 ? 256 : cols >= 64 ? 64 : 32);
  const hvk::Pipeline& p = g.pipeline("layernorm", 4, sizeof(LnPush), {local});
  uint32_t limit = g.ctx.limits().maxComputeWorkGroupCount[0];
  uint32_t gx = std::min<uint32_t>(rows, limit), gy = (rows + gx - 1) / gx;
  g.rec.dispatch(p, b, &push, sizeof(push), gx, gy, 1, label);
}

}  // namespace haptic::ops
