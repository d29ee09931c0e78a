#pragma once
// The video decoder on Vulkan (SPEC §1); CPU twin: model/ref/decoder_ref.h.
#include "model/config.h"
#include "model/vk_weights.h"

#include <vector>

namespace haptic {

class DecoderVk {
 public:
  DecoderVk(const ModelConfig& c, VkWeightLoader& load);
  // B clips of T frames; crop and full tokens (B·T·tokens, context) on the device. Returns the
  // final token per frame (B·T, D) from `acts`.
  hvk::Slice record(ops::Gpu& g, hvk::Arena& acts, const hvk::Slice& crop_tokens,
                    const hvk::Slice& full_tokens, int B, int T, int tokens) const;

 private:
  struct Cross {
    VkNorm norm;
    VkLinear to_q, to_kv, to_out;
  };
  struct Block {
    VkNorm sa_norm;
    VkLinear sa_v, sa_out;  // one token per frame: only the v rows of to_qkv matter
    Cross crop;
    VkNorm xv_norm;
    VkLinear xv_qkv, xv_out;
    Cross global;
    VkNorm ff_norm;
    VkLinear ff1, ff2;
  };
  void cross(ops::Gpu& g, const Cross& c, const hvk::Slice& x, const hvk::Slice& h,
             const hvk::Slice& q, const hvk::Slice& kv, const hvk::Slice& o,
             const hvk::Slice& context, int N, int tokens) const;
  DecoderConfig c_;
  hvk::Slice query_;  // (D): to_token_embedding.bias + pos_embedding[0, 0]
  hvk::Slice pe_;     // (pos_table_len, D) frame encoding
  std::vector<Block> blocks_;
};

}  // namespace haptic
