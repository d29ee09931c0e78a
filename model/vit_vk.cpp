#include "model/vit_vk.h"

#include <cmath>
#include <string>

namespace haptic {

void record_linear(ops::Gpu& g, const VkLinear& l, const hvk::Slice& x, const hvk::Slice& y, int M,
                   ref::Act act, const hvk::Slice& residual, const char* label, uint32_t x_off,
                   uint32_t ldx) {
  ops::Linear a;
  a.x = x;
  a.x_off = x_off;
  a.ldx = ldx;
  a.w = l.w;
  a.w_f16 = l.f16;
  a.b = l.b;
  a.r = residual;
  a.y = y;
  a.M = M;
  a.N = l.out;
  a.K = l.in;
  a.act = act;
  ops::linear(g, a, label);
}

VitVk::VitVk(const ModelConfig& c, VkWeightLoader& load) : c_(c.vit), image_size_(c.image_size) {
  const int C = c_.embed_dim, P = c_.patch, T = c_.tokens();
  // The conv weight (C, 3, P, P) is already the (C, 3·P·P) matrix im2col needs.
  patch_ = load.linear("backbone.patch_embed.proj", C, 3 * P * P, true, 0, -1, {C, 3, P, P});
  auto pe = load.host("backbone.pos_embed", {1, T + 1, C});
  std::vector<float> pos(size_t(T) * C);
  for (int i = 0; i < T; ++i)
    for (int j = 0; j < C; ++j) pos[size_t(i) * C + j] = pe[size_t(1 + i) * C + j] + pe[j];
  pos_ = load.floats(pos);
  for (int b = 0; b < c_.depth; ++b) {
    const std::string k = "backbone.blocks." + std::to_string(b) + ".";
    Block blk;
    blk.norm1 = load.norm(k + "norm1", C);
    blk.norm2 = load.norm(k + "norm2", C);
    blk.qkv = load.linear(k + "attn.qkv", 3 * C, C, true);
    blk.proj = load.linear(k + "attn.proj", C, C, true);
    blk.fc1 = load.linear(k + "mlp.fc1", c_.mlp_dim, C, true);
    blk.fc2 = load.linear(k + "mlp.fc2", C, c_.mlp_dim, true);
    blocks_.push_back(blk);
  }
  last_norm_ = load.norm("backbone.last_norm", C);
}

hvk::Slice VitVk::record(ops::Gpu& g, hvk::Arena& acts, const hvk::Slice& images, int n) const {
  const int C = c_.embed_dim, T = c_.tokens(), rows = n * T, H = c_.num_heads, dh = c_.head_dim();
  const size_t f = sizeof(float);
  hvk::Slice x = acts.alloc(size_t(rows) * C * f);
  hvk::Slice h = acts.alloc(size_t(rows) * C * f);
  hvk::Slice qkv = acts.alloc(size_t(rows) * 3 * C * f);
  hvk::Slice att = acts.alloc(size_t(rows) * C * f);
  hvk::Slice mlp = acts.alloc(size_t(rows) * c_.mlp_dim * f);

  ops::PatchEmbed pe;
  pe.img = images;
  pe.N = n;
  pe.H = image_size_;
  pe.Wfull = image_size_;
  pe.col0 = c_.crop_col0;
  pe.Wc = c_.img_w;
  pe.pad = c_.pad;
  pe.patch = c_.patch;
  pe.C = C;
  // im2col's scratch is as large as the MLP buffer holds at ViT-H (768 vs 5120 columns), so it
  // borrows that buffer when it fits.
  const size_t cols_bytes = size_t(rows) * 3 * c_.patch * c_.patch * f;
  pe.cols = cols_bytes <= mlp.size ? mlp.sub(0, cols_bytes) : acts.alloc(cols_bytes);
  pe.w = patch_.w;
  pe.w_f16 = patch_.f16;
  pe.b = patch_.b;
  pe.out = x;
  ops::patch_embed(g, pe);
  ops::add_row(g, x, pos_, n, T * C, "pos_embed");

  const float scale = 1.f / std::sqrt(float(dh));
  for (const Block& b : blocks_) {
    ops::layernorm(g, x, b.norm1.g, b.norm1.b, h, rows, C, c_.ln_eps);
    record_linear(g, b.qkv, h, qkv, rows, ref::Act::None, {}, "vit qkv");
    ops::Attention a;
    a.q = qkv; a.ldq = 3 * C;
    a.k = qkv; a.k_off = C; a.ldk = 3 * C;
    a.v = qkv; a.v_off = 2 * C; a.ldv = 3 * C;
    a.o = att;
    a.batch = n; a.heads = H; a.Lq = T; a.Lk = T; a.dh = dh; a.scale = scale;
    ops::attention(g, a, "vit attention");
    record_linear(g, b.proj, att, x, rows, ref::Act::None, x, "vit proj");
    ops::layernorm(g, x, b.norm2.g, b.norm2.b, h, rows, C, c_.ln_eps);
    record_linear(g, b.fc1, h, mlp, rows, ref::Act::Gelu, {}, "vit fc1");
    record_linear(g, b.fc2, mlp, x, rows, ref::Act::None, x, "vit fc2");
  }
  ops::layernorm(g, x, last_norm_.g, last_norm_.b, h, rows, C, c_.ln_eps);
  return h;
}

}  // namespace haptic
