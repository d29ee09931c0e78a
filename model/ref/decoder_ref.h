#pragma once
// The video transformer decoder on the CPU (SPEC §1): one query token per frame; per block
// self-attention, crop cross-attention, cross-view attention over the clip's frames (frame
// encoding on the norm input only), global cross-attention, feed-forward; no final norm.
#include "model/config.h"
#include "model/io/weights.h"
#include "model/ref/ref_weights.h"
#include "model/ref/tap.h"

#include <vector>

namespace haptic::ref {

class DecoderRef {
 public:
  // bf16: every product with a weight in bf16 (gemm_bf16.h); norms, attention and the
  // residuals stay float32.
  explicit DecoderRef(const Weights& w, bool bf16 = false);
  const DecoderConfig& config() const { return c_; }

  // crop_ctx, full_ctx: (B*T, L, context_dim) ViT tokens of the crops and the full frames, row
  // b*T + t. Returns the output token per frame (B*T, D). Taps `tok_emb` and
  // `dec{i}_{sa,ca,xview,global,ff}_{in,out}` (sublayer input before its norm — for xview
  // x + PE — and its output before the residual add).
  std::vector<float> run(const float* crop_ctx, const float* full_ctx, int L, int B, int T,
                         const Tap* t = nullptr) const;

 private:
  struct SelfAttn {
    Norm norm;
    Linear qkv;  // (3*inner, D), no bias
    Linear out;  // (D, inner)
  };
  struct CrossAttn {
    Norm norm;
    Linear q;    // (inner, D), no bias
    Linear out;  // (D, inner)
  };
  struct FeedForward {
    Norm norm;
    Linear fc1, fc2;
  };
  struct Block {
    SelfAttn sa;        // over one token: only the value rows of qkv matter
    Linear sa_v;        // those rows, (inner, D)
    CrossAttn ca;
    SelfAttn xview;
    CrossAttn global;
    FeedForward ff;
  };
  // kv: this block's keys at kv[0..inner), values at kv[inner..2*inner) of rows ld apart.
  // x += l(in): fused into one product, or with the sublayer output tapped as `name`_out.
  void residual_out(const Linear& l, const float* in, int N, const std::string& name,
                    std::vector<float>& x, const Tap* t) const;
  void cross(const CrossAttn& a, const float* kv, int ld, int L, int N, const std::string& name,
             std::vector<float>& x, const Tap* t) const;

  DecoderConfig c_;
  std::vector<float> query_;     // (D): to_token_embedding.bias + pos_embedding[0, 0]
  std::vector<float> tok_emb_;   // (D): the embedding of the zero token, for the tap
  std::vector<float> pe_;        // (pos_table_len, D) frame encoding from the checkpoint
  std::vector<Block> blocks_;
  // The to_kv weights (2*inner, context) of one kind of cross-attention, every block's
  // stacked, (depth*2*inner, context): block d's keys then values are rows d*2*inner ..; the
  // context is the same for all blocks, so one product per window gives every block its keys
  // and values.
  Linear ca_kv_, global_kv_;
  mutable FloatBuffer kv_crop_, kv_full_;  // kept between windows (first touch is slow)
};

}  // namespace haptic::ref
