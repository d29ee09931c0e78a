#pragma once
// The whole HaPTIC network on the CPU (SPEC §1), the `--backend cpu` path and the reference the
// Vulkan network is checked against. Weights are converted to float32 once, at construction.
#include "model/io/weights.h"
#include "model/network_io.h"
#include "model/ref/decoder_ref.h"
#include "model/ref/heads_ref.h"
#include "model/ref/tap.h"
#include "model/ref/vit_ref.h"

#include <mutex>
#include <vector>

namespace haptic::ref {

class RefNetwork {
 public:
  // bf16: the ViT's and the decoder's matrix products in bf16 with float32 sums (gemm_bf16.h),
  // their weights converted once here; the heads, norms, attention and residuals in float32.
  explicit RefNetwork(const Weights& w, bool bf16 = false);
  bool bf16() const { return bf16_; }
  const ModelConfig& config() const { return c_; }

  // One window of B clips × T frames. The crops and the full frames go through the shared ViT
  // as one batch of 2·B·T images. Taps (see VitRef, DecoderRef) carry the suffix `_crop` /
  // `_full` for the ViT stages.
  NetOutputs run(const WindowInput& in, bool want_features, const Tap* t = nullptr) const;

 private:
  ModelConfig c_;
  bool bf16_;
  VitRef vit_;
  DecoderRef dec_;
  HeadsRef heads_;
  // Kept between windows: a fresh page costs more than the arithmetic on it. Windows on one
  // network run one at a time.
  mutable FloatBuffer images_;
  mutable std::mutex mu_;
};

NetOutputs forward_ref(const Weights& w, const WindowInput& in, bool want_features);

// Throws InputError unless `in` holds B·T images of (3, image_size, image_size) each for both
// image sets and 1 <= T <= the frame table's length.
void check_window(const ModelConfig& c, const WindowInput& in);

}  // namespace haptic::ref
