#pragma once
// The ViT backbone on the CPU (SPEC §1): column slice, zero-padded patch embedding, position
// rows, pre-norm blocks, final LayerNorm.
#include "model/config.h"
#include "model/io/weights.h"
#include "model/ref/ref_weights.h"
#include "model/ref/tap.h"

#include <vector>

namespace haptic::ref {

class VitRef {
 public:
  // bf16: the blocks' four products in bf16 (gemm_bf16.h); the patch embedding, norms,
  // attention's own products and everything else stay float32.
  explicit VitRef(const Weights& w, bool bf16 = false);
  const VitConfig& config() const { return c_; }

  // `images` (n, 3, image_size, image_size) normalised, full width: the slice happens here.
  // Returns the final-norm tokens (n, tokens, C), row-major token index r*gw + c, held in the
  // backbone's workspace: valid until the next call, and calls must not overlap.
  // Taps `patch_embed` and `block0` over all n images.
  const FloatBuffer& run(const float* images, int n, const Tap* t = nullptr) const;

 private:
  struct Block {
    Norm norm1, norm2;
    Linear qkv, proj, fc1, fc2;
  };
  VitConfig c_;
  int image_w_ = 0;           // input width before the column slice
  std::vector<float> patch_w_, patch_b_;
  std::vector<float> pos_;    // (tokens, C): pos_embed[1 + i] + pos_embed[0]
  std::vector<Block> blocks_;
  Norm last_norm_;
  // Activations, kept between windows: a fresh page costs ~10 µs on first touch, more than
  // the arithmetic on it.
  struct Work {
    FloatBuffer x, h, qkv, att, mlp;
  };
  mutable Work ws_;
};

}  // namespace haptic::ref
