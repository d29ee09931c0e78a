#include "model/ops/ops.h"

#include <stdexcept>

namespace haptic::ops {

namespace {
struct MatmulPush {
  uint32_t M, N, K, x_off, w_off, y_off, r_off, ldx, ldy;
};
}  // namespace

void linear(Gpu& g, const Linear& a, const char* label) {
  if (a.M <= 0 || a.N <= 0 || a.K <= 0) throw std::invalid_argument("linear: empty shape");
  const uint32_t ldx = a.ldx ? a.ldx : a.K, ldy = a.ldy ? a.ldy : a.N;
  const bool bias = static_cast<bool>(a.b), res = static_cast<bool>(a.r);
  // Rows of a few tokens (the decoder's per-frame queries) want one row per invocation and
  // wide workgroups along N; the ViT's thousands of rows want square 4×4 register blocks.
  const bool thin = a.M <= 8;
  const uint32_t lx = thin ? 64 : 8, ly = thin ? 1 : 8, tm = thin ? 1 : 4, tn = 4;
  const hvk::Pipeline& p =
      g.pipeline(a.w_f16 ? "matmul_f16w" : "matmul", 5, sizeof(MatmulPush),
                 {lx, ly, tm, tn, bias ? 1u : 0u, a.act == ref::Act::Gelu ? 1u : 0u, res ? 1u : 0u});
  MatmulPush push{static_cast<uint32_t>(a.M), static_cast<uint32_t>(a.N), static_cast<uint32_t>(a.K),
                  a.x_off, 0, a.y_off, a.r_off, ldx, ldy};
  uint32_t gx = (a.N + lx * tn - 1) / (lx * tn);
  uint32_t gy = (a.M + ly * tm - 1) / (ly * tm);
  g.rec.dispatch(p, {hvk::in(a.x), hvk::in(a.w), hvk::in(bias ? a.b : g.dummy),
                     hvk::in(res ? a.r : g.dummy), hvk::out(a.y)},
                 &push, sizeof(push), gx, gy, 1, label);
}

}  // namespace haptic::ops
