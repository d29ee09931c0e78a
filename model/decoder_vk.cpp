#include "model/decoder_vk.h"

#include "model/vit_vk.h"

#include <cmath>
#include <string>

namespace haptic {

namespace {
const std::string kT = "mano_head.transformer.";
const std::string kL = kT + "transformer.";
}  // namespace

DecoderVk::DecoderVk(const ModelConfig& c, VkWeightLoader& load) : c_(c.dec) {
  const int D = c_.dim, I = c_.inner(), Cx = c_.context_dim;
  auto bias = load.host(kT + "to_token_embedding.bias", {D});
  auto pos = load.host(kT + "pos_embedding", {1, 1, D});
  for (int i = 0; i < D; ++i) bias[i] += pos[i];
  query_ = load.floats(bias);
  pe_ = load.floats(load.host(kL + "pos_enc_f.pos_table", {1, c_.pos_table_len, D}));
  auto cross = [&](const std::string& k) {
    Cross x;
    x.norm = load.norm(k + ".norm", D);
    x.to_q = load.linear(k + ".fn.to_q", I, D, false);
    x.to_kv = load.linear(k + ".fn.to_kv", 2 * I, Cx, false);
    x.to_out = load.linear(k + ".fn.to_out.0", D, I, true);
    return x;
  };
  for (int i = 0; i < c_.depth; ++i) {
    const std::string s = std::to_string(i);
    Block b;
    b.sa_norm = load.norm(kL + "layers." + s + ".0.norm", D);
    b.sa_v = load.linear(kL + "layers." + s + ".0.fn.to_qkv", 3 * I, D, false, 2 * I, I);
    b.sa_out = load.linear(kL + "layers." + s + ".0.fn.to_out.0", D, I, true);
    b.crop = cross(kL + "layers." + s + ".1");
    b.xv_norm = load.norm(kL + "cross_view_layers." + s + ".0.norm", D);
    b.xv_qkv = load.linear(kL + "cross_view_layers." + s + ".0.fn.to_qkv", 3 * I, D, false);
    b.xv_out = load.linear(kL + "cross_view_layers." + s + ".0.fn.to_out.0", D, I, true);
    b.global = cross(kL + "global_layers." + s + ".0");
    b.ff_norm = load.norm(kL + "layers." + s + ".2.norm", D);
    b.ff1 = load.linear(kL + "layers." + s + ".2.fn.net.0", c_.mlp_dim, D, true);
    b.ff2 = load.linear(kL + "layers." + s + ".2.fn.net.3", D, c_.mlp_dim, true);
    blocks_.push_back(b);
  }
}

void DecoderVk::cross(ops::Gpu& g, const Cross& c, const hvk::Slice& x, const hvk::Slice& h,
                      const hvk::Slice& q, const hvk::Slice& kv, const hvk::Slice& o,
                      const hvk::Slice& context, int N, int tokens) const {
  const int D = c_.dim, I = c_.inner();
  ops::layernorm(g, x, c.norm.g, c.norm.b, h, N, D, c_.ln_eps);
  record_linear(g, c.to_q, h, q, N, ref::Act::None, {}, "dec to_q");
  record_linear(g, c.to_kv, context, kv, N * tokens, ref::Act::None, {}, "dec to_kv");
  ops::Attention a;
  a.q = q; a.ldq = I;
  a.k = kv; a.ldk = 2 * I;
  a.v = kv; a.v_off = I; a.ldv = 2 * I;
  a.o = o;
  a.batch = N; a.heads = c_.heads; a.Lq = 1; a.Lk = tokens; a.dh = c_.dim_head;
  a.scale = 1.f / std::sqrt(float(c_.dim_head));
  ops::attention(g, a, "dec cross attention");
  record_linear(g, c.to_out, o, x, N, ref::Act::None, x, "dec to_out");
}

hvk::Slice DecoderVk::record(ops::Gpu& g, hvk::Arena& acts, const hvk::Slice& crop_tokens,
                             const hvk::Slice& full_tokens, int B, int T, int tokens) const {
  const int N = B * T, D = c_.dim, I = c_.inner();
  const size_t f = sizeof(float);
  hvk::Slice x = acts.alloc(size_t(N) * D * f);
  hvk::Slice h = acts.alloc(size_t(N) * D * f);
  hvk::Slice q = acts.alloc(size_t(N) * 3 * I * f);
  hvk::Slice o = acts.alloc(size_t(N) * I * f);
  hvk::Slice kv = acts.alloc(size_t(N) * tokens * 2 * I * f);
  hvk::Slice ff = acts.alloc(size_t(N) * c_.mlp_dim * f);

  g.rec.fill(x, 0);
  ops::add_row(g, x, query_, N, D, "dec query");
  const float scale = 1.f / std::sqrt(float(c_.dim_head));
  for (const Block& b : blocks_) {
    ops::layernorm(g, x, b.sa_norm.g, b.sa_norm.b, h, N, D, c_.ln_eps);
    record_linear(g, b.sa_v, h, o, N, ref::Act::None, {}, "dec sa v");
    record_linear(g, b.sa_out, o, x, N, ref::Act::None, x, "dec sa out");

    cross(g, b.crop, x, h, q, kv, o, crop_tokens, N, tokens);

    // The frame encoding enters the norm's input only; row b·T + t takes PE[t].
    ops::add_row_to(g, x, pe_, h, B, T * D, "dec frame encoding");
    ops::layernorm(g, h, b.xv_norm.g, b.xv_norm.b, h, N, D, c_.ln_eps);
    record_linear(g, b.xv_qkv, h, q, N, ref::Act::None, {}, "dec xview qkv");
    ops::Attention a;
    a.q = q; a.ldq = 3 * I;
    a.k = q; a.k_off = I; a.ldk = 3 * I;
    a.v = q; a.v_off = 2 * I; a.ldv = 3 * I;
    a.o = o;
    a.batch = B; a.heads = c_.heads; a.Lq = T; a.Lk = T; a.dh = c_.dim_head; a.scale = scale;
    ops::attention(g, a, "dec xview attention");
    record_linear(g, b.xv_out, o, x, N, ref::Act::None, x, "dec xview out");

    cross(g, b.global, x, h, q, kv, o, full_tokens, N, tokens);

    ops::layernorm(g, x, b.ff_norm.g, b.ff_norm.b, h, N, D, c_.ln_eps);
    record_linear(g, b.ff1, h, ff, N, ref::Act::Gelu, {}, "dec ff1");
    record_linear(g, b.ff2, ff, x, N, ref::Act::None, x, "dec ff2");
  }
  return x;
}

}  // namespace haptic
