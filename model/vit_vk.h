#pragma once
// The ViT backbone on Vulkan (SPEC §1); CPU twin: model/ref/vit_ref.h.
#include "model/config.h"
#include "model/vk_weights.h"

#include <vector>

namespace haptic {

class VitVk {
 public:
  VitVk(const ModelConfig& c, VkWeightLoader& load);
  // Records the backbone over `n` images (n, 3, image_size, image_size) already on the device;
  // returns the final-norm tokens (n·tokens, C), allocated from `acts`.
  hvk::Slice record(ops::Gpu& g, hvk::Arena& acts, const hvk::Slice& images, int n) const;

 private:
  struct Block {
    VkNorm norm1, norm2;
    VkLinear qkv, proj, fc1, fc2;
  };
  VitConfig c_;
  int image_size_ = 256;
  VkLinear patch_;
  hvk::Slice pos_;  // (tokens, C): pos_embed[1 + i] + pos_embed[0]
  std::vector<Block> blocks_;
  VkNorm last_norm_;
};

// y = act(x·Wᵀ + b) [+ r] for a prepared layer.
void record_linear(ops::Gpu& g, const VkLinear& l, const hvk::Slice& x, const hvk::Slice& y, int M,
                   ref::Act act = ref::Act::None, const hvk::Slice& residual = {},
                   const char* label = "linear", uint32_t x_off = 0, uint32_t ldx = 0);

}  // namespace haptic
