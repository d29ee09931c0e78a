#include "model/ref/vit_ref.h"

#include "model/ref/linear_layer.h"
#include "model/ref/ops_ref.h"

#include <cmath>

namespace haptic::ref {

VitRef::VitRef(const Weights& w, bool bf16) : c_(w.config.vit), image_w_(w.config.image_size) {
  const int C = c_.embed_dim, L = c_.tokens(), p = c_.patch;
  patch_w_ = take(w, "backbone.patch_embed.proj.weight", {C, 3, p, p});
  patch_b_ = take(w, "backbone.patch_embed.proj.bias", {C});
  // The class-token row is added to every patch token; no class token enters the sequence.
  const std::vector<float> pe = take(w, "backbone.pos_embed", {1, L + 1, C});
  pos_.resize(size_t(L) * C);
  for (int i = 0; i < L; ++i)
    for (int j = 0; j < C; ++j) pos_[size_t(i) * C + j] = pe[size_t(1 + i) * C + j] + pe[j];
  blocks_.resize(c_.depth);
  for (int d = 0; d < c_.depth; ++d) {
    const std::string k = "backbone.blocks." + std::to_string(d);
    Block& b = blocks_[d];
    b.norm1 = take_norm(w, k + ".norm1", C);
    b.norm2 = take_norm(w, k + ".norm2", C);
    b.qkv = take_linear(w, k + ".attn.qkv", 3 * C, C, true);
    b.proj = take_linear(w, k + ".attn.proj", C, C, true);
    b.fc1 = take_linear(w, k + ".mlp.fc1", c_.mlp_dim, C, true);
    b.fc2 = take_linear(w, k + ".mlp.fc2", C, c_.mlp_dim, true);
    if (bf16) {
      // Packed for a video window's rows: both image sets of 8 frames.
      const int rows = 2 * 8 * L;
      for (Linear* l : {&b.qkv, &b.proj, &b.fc1, &b.fc2}) to_bf16(*l, rows);
    }
  }
  last_norm_ = take_norm(w, "backbone.last_norm", C);
}

const FloatBuffer& VitRef::run(const float* images, int n, const Tap* t) const {
  const int C = c_.embed_dim, L = c_.tokens(), H = c_.num_heads, dh = c_.head_dim();
  const int M = n * L;
  auto sized = [](FloatBuffer& v, size_t count) -> FloatBuffer& {
    if (v.size() < count) v.resize(count);
    return v;
  };
  float* x = sized(ws_.x, size_t(M) * C).data();
  float* h = sized(ws_.h, size_t(M) * C).data();
  float* qkv = sized(ws_.qkv, size_t(M) * 3 * C).data();
  float* att = sized(ws_.att, size_t(M) * C).data();
  float* mlp = sized(ws_.mlp, size_t(M) * c_.mlp_dim).data();
  patch_embed(images, n, c_.img_h, image_w_, c_.crop_col0, c_.img_w, c_.pad, c_.patch,
              patch_w_.data(), patch_b_.data(), C, x);
  tap(t, "patch_embed", x, size_t(M) * C);
  for (int i = 0; i < n; ++i) add(x + size_t(i) * L * C, pos_.data(), int64_t(L) * C);

  const float scale = float(1.0 / std::sqrt(double(dh)));
  for (size_t d = 0; d < blocks_.size(); ++d) {
    const Block& b = blocks_[d];
    layernorm(x, b.norm1.g.data(), b.norm1.b.data(), h, M, C, c_.ln_eps);
    apply(b.qkv, h, qkv, M);
    // [q | k | v] side by side in each row; head h uses channels h*dh .. of each third.
    attention(qkv, 3 * C, qkv + C, 3 * C, qkv + 2 * C, 3 * C, att, C,
              n, H, L, L, dh, scale);
    apply(b.proj, att, x, M, Act::None, x);
    layernorm(x, b.norm2.g.data(), b.norm2.b.data(), h, M, C, c_.ln_eps);
    apply(b.fc1, h, mlp, M, Act::Gelu);
    apply(b.fc2, mlp, x, M, Act::None, x);
    if (d == 0) tap(t, "block0", x, size_t(M) * C);
  }
  layernorm(x, last_norm_.g.data(), last_norm_.b.data(), h, M, C, c_.ln_eps);
  // The workspace may be larger than this call needs (an earlier, bigger window).
  ws_.h.resize(size_t(M) * C);
  return ws_.h;
}

}  // namespace haptic::ref
