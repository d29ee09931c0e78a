#include "model/ops/ops.h"

#include <stdexcept>

namespace haptic::ops {

namespace {
struct Im2colPush {
  uint32_t N, H, Wfull, col0, Wc, pad, patch, gh, gw;
};
}  // namespace

void patch_embed(Gpu& g, const PatchEmbed& a) {
  const int gh = a.gh(), gw = a.gw(), kk = 3 * a.patch * a.patch;
  if (gh <= 0 || gw <= 0) throw std::invalid_argument("patch_embed: empty patch grid");
  const uint64_t rows = static_cast<uint64_t>(a.N) * gh * gw;
  if (a.cols.size < rows * kk * sizeof(float))
    throw std::invalid_argument("patch_embed: scratch too small");
  const uint32_t local = g.local_1d(256);
  const hvk::Pipeline& p = g.pipeline("im2col_patch", 2, sizeof(Im2colPush), {local});
  Im2colPush push{static_cast<uint32_t>(a.N), static_cast<uint32_t>(a.H),
                  static_cast<uint32_t>(a.Wfull), static_cast<uint32_t>(a.col0),
                  static_cast<uint32_t>(a.Wc), static_cast<uint32_t>(a.pad),
                  static_cast<uint32_t>(a.patch), static_cast<uint32_t>(gh), static_cast<uint32_t>(gw)};
  g.dispatch_1d(p, {hvk::in(a.img), hvk::out(a.cols)}, &push, sizeof(push), rows * kk, local,
                "im2col_patch");
  Linear l;
  l.x = a.cols;
  l.w = a.w;
  l.w_f16 = a.w_f16;
  l.b = a.b;
  l.y = a.out;
  l.M = static_cast<int>(rows);
  l.N = a.C;
  l.K = kk;
  linear(g, l, "patch_embed");
}

}  // namespace haptic::ops
