#include "model/ref/decoder_ref.h"

#include "model/ref/linear_layer.h"
#include "model/ref/ops_ref.h"

#include <cmath>

namespace haptic::ref {

namespace {

const std::string kT = "mano_head.transformer.";
const std::string kL = kT + "transformer.";

}  // namespace

DecoderRef::DecoderRef(const Weights& w, bool bf16) : c_(w.config.dec) {
  const int D = c_.dim, I = c_.inner(), Cx = c_.context_dim;
  // The query token is a single zero scalar: Linear(1 -> D) gives exactly its bias (the weight
  // is read for its shape only, 0·w being 0 for any finite w).
  take(w, kT + "to_token_embedding.weight", {D, 1});
  tok_emb_ = take(w, kT + "to_token_embedding.bias", {D});
  const std::vector<float> pos = take(w, kT + "pos_embedding", {1, 1, D});
  query_.resize(D);
  for (int j = 0; j < D; ++j) query_[j] = tok_emb_[j] + pos[j];
  pe_ = take(w, kL + "pos_enc_f.pos_table", {1, c_.pos_table_len, D});

  auto self_attn = [&](const std::string& k) {
    return SelfAttn{take_norm(w, k + ".norm", D), take_linear(w, k + ".fn.to_qkv", 3 * I, D, false),
                    take_linear(w, k + ".fn.to_out.0", D, I, true)};
  };
  ca_kv_.w.reserve(size_t(c_.depth) * 2 * I * Cx);
  global_kv_.w.reserve(size_t(c_.depth) * 2 * I * Cx);
  auto cross_attn = [&](const std::string& k, Linear& kv) {
    const Linear l = take_linear(w, k + ".fn.to_kv", 2 * I, Cx, false);
    kv.w.insert(kv.w.end(), l.w.begin(), l.w.end());
    return CrossAttn{take_norm(w, k + ".norm", D), take_linear(w, k + ".fn.to_q", I, D, false),
                     take_linear(w, k + ".fn.to_out.0", D, I, true)};
  };
  blocks_.resize(c_.depth);
  for (int d = 0; d < c_.depth; ++d) {
    const std::string i = std::to_string(d);
    Block& b = blocks_[d];
    b.sa = self_attn(kL + "layers." + i + ".0");
    b.sa_v.out = I;
    b.sa_v.in = D;
    b.sa_v.w.assign(b.sa.qkv.w.begin() + size_t(2) * I * D, b.sa.qkv.w.end());
    b.sa.qkv = Linear{};  // q and k rows never matter for a one-token sequence
    b.ca = cross_attn(kL + "layers." + i + ".1", ca_kv_);
    b.xview = self_attn(kL + "cross_view_layers." + i + ".0");
    b.global = cross_attn(kL + "global_layers." + i + ".0", global_kv_);
    const std::string f = kL + "layers." + i + ".2";
    b.ff = FeedForward{take_norm(w, f + ".norm", D), take_linear(w, f + ".fn.net.0", c_.mlp_dim, D, true),
                       take_linear(w, f + ".fn.net.3", D, c_.mlp_dim, true)};
  }
  for (Linear* kv : {&ca_kv_, &global_kv_}) {
    kv->out = c_.depth * 2 * I;
    kv->in = Cx;
  }
  if (bf16) {
    // Packed for a video window of one clip: 8 query rows, 8·L context rows.
    const int N = 8, L = w.config.vit.tokens();
    to_bf16(ca_kv_, N * L);
    to_bf16(global_kv_, N * L);
    for (Block& b : blocks_)
      for (Linear* l : {&b.sa_v, &b.sa.out, &b.ca.q, &b.ca.out, &b.xview.qkv, &b.xview.out,
                        &b.global.q, &b.global.out, &b.ff.fc1, &b.ff.fc2})
        to_bf16(*l, N);
  }
}

void DecoderRef::cross(const CrossAttn& a, const float* kv, int ld, int L, int N,
                       const std::string& name, std::vector<float>& x, const Tap* t) const {
  const int D = c_.dim, I = c_.inner();
  std::vector<float> h(size_t(N) * D), q(size_t(N) * I), o(size_t(N) * I);
  tap(t, name + "_in", x.data(), x.size());
  layernorm(x.data(), a.norm.g.data(), a.norm.b.data(), h.data(), N, D, c_.ln_eps);
  apply(a.q, h.data(), q.data(), N);
  // One query per frame against that frame's L context tokens.
  attention(q.data(), I, kv, ld, kv + I, ld, o.data(), I, N, c_.heads, 1, L, c_.dim_head,
            float(1.0 / std::sqrt(double(c_.dim_head))));
  residual_out(a.out, o.data(), N, name, x, t);
}

void DecoderRef::residual_out(const Linear& l, const float* in, int N, const std::string& name,
                              std::vector<float>& x, const Tap* t) const {
  if (t && *t) {
    std::vector<float> y(size_t(N) * l.out);
    apply(l, in, y.data(), N);
    tap(t, name + "_out", y.data(), y.size());
    add(x.data(), y.data(), int64_t(y.size()));
  } else {
    apply(l, in, x.data(), N, Act::None, x.data());
  }
}

std::vector<float> DecoderRef::run(const float* crop_ctx, const float* full_ctx, int L, int B,
                                   int T, const Tap* t) const {
  const int D = c_.dim, I = c_.inner(), N = B * T;
  const float scale = float(1.0 / std::sqrt(double(c_.dim_head)));
  std::vector<float> x(size_t(N) * D);
  for (int n = 0; n < N; ++n) std::copy(query_.begin(), query_.end(), x.begin() + size_t(n) * D);
  if (t && *t) {
    std::vector<float> e(size_t(N) * D);
    for (int n = 0; n < N; ++n) std::copy(tok_emb_.begin(), tok_emb_.end(), e.begin() + size_t(n) * D);
    tap(t, "tok_emb", e.data(), e.size());
  }
  // Keys and values of every block's cross-attentions: two products per window.
  const int KV = int(blocks_.size()) * 2 * I;
  const size_t kv_size = size_t(N) * L * KV;
  if (kv_crop_.size() < kv_size) kv_crop_.resize(kv_size);
  if (kv_full_.size() < kv_size) kv_full_.resize(kv_size);
  apply(ca_kv_, crop_ctx, kv_crop_.data(), N * L);
  apply(global_kv_, full_ctx, kv_full_.data(), N * L);
  std::vector<float> h(size_t(N) * D), in(size_t(N) * D), v(size_t(N) * I),
      qkv(size_t(N) * 3 * I), o(size_t(N) * I), m(size_t(N) * c_.mlp_dim);
  for (size_t d = 0; d < blocks_.size(); ++d) {
    const Block& b = blocks_[d];
    const std::string p = "dec" + std::to_string(d) + "_";
    // 1. Per-frame self-attention over a single token: softmax of one score is 1, so the
    //    output is the value projection.
    tap(t, p + "sa_in", x.data(), x.size());
    layernorm(x.data(), b.sa.norm.g.data(), b.sa.norm.b.data(), h.data(), N, D, c_.ln_eps);
    apply(b.sa_v, h.data(), v.data(), N);
    residual_out(b.sa.out, v.data(), N, p + "sa", x, t);
    // 2. Crop cross-attention.
    cross(b.ca, kv_crop_.data() + size_t(d) * 2 * I, KV, L, N, p + "ca", x, t);
    // 3. Cross-view attention over the T frames of each clip; the frame encoding enters the
    //    norm input only, the residual adds to the un-encoded x.
    for (int n = 0; n < N; ++n)
      for (int j = 0; j < D; ++j)
        in[size_t(n) * D + j] = x[size_t(n) * D + j] + pe_[size_t(n % T) * D + j];
    tap(t, p + "xview_in", in.data(), in.size());
    layernorm(in.data(), b.xview.norm.g.data(), b.xview.norm.b.data(), h.data(), N, D, c_.ln_eps);
    apply(b.xview.qkv, h.data(), qkv.data(), N);
    attention(qkv.data(), 3 * I, qkv.data() + I, 3 * I, qkv.data() + 2 * I, 3 * I, o.data(), I, B,
              c_.heads, T, T, c_.dim_head, scale);
    residual_out(b.xview.out, o.data(), N, p + "xview", x, t);
    // 4. Global cross-attention to the full frame's tokens.
    cross(b.global, kv_full_.data() + size_t(d) * 2 * I, KV, L, N, p + "global", x, t);
    // 5. Feed-forward.
    tap(t, p + "ff_in", x.data(), x.size());
    layernorm(x.data(), b.ff.norm.g.data(), b.ff.norm.b.data(), h.data(), N, D, c_.ln_eps);
    apply(b.ff.fc1, h.data(), m.data(), N, Act::Gelu);
    residual_out(b.ff.fc2, m.data(), N, p + "ff", x, t);
  }
  return x;
}

}  // namespace haptic::ref
