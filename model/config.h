#pragma once
// Every dimension of the network. It travels in the safetensors `__metadata__` (key
// "haptic_config", a JSON string) so a weight file of any size configures the engine.
#include <nlohmann/json_fwd.hpp>

#include <cstdint>
#include <string>

namespace haptic {

struct VitConfig {
  int embed_dim = 1280;
  int depth = 32;
  int num_heads = 16;
  int mlp_dim = 5120;
  int patch = 16;
  int pad = 2;          // zero padding of the patch convolution, all four sides
  int img_h = 256;      // after the column slice
  int img_w = 192;
  int crop_col0 = 32;   // first input column kept of the 256-wide image
  float ln_eps = 1e-6f;
  int grid_h() const { return (img_h + 2 * pad - patch) / patch + 1; }
  int grid_w() const { return (img_w + 2 * pad - patch) / patch + 1; }
  int tokens() const { return grid_h() * grid_w(); }
  int head_dim() const { return embed_dim / num_heads; }
};

struct DecoderConfig {
  int dim = 1024;
  int depth = 6;
  int heads = 8;
  int dim_head = 64;
  int mlp_dim = 1024;
  int context_dim = 1280;
  int num_frames = 8;   // the window T the model was trained with
  int pos_table_len = 30;
  int npose = 96;       // 16 joints x 6D
  int nbetas = 10;
  int ncam = 3;
  int aux_dim = 1;
  float ln_eps = 1e-5f;
  int inner() const { return heads * dim_head; }
};

struct ModelConfig {
  VitConfig vit;
  DecoderConfig dec;
  float focal_length = 5000.f;
  int image_size = 256;
  // Throws InputError naming the field when a value is impossible.
  void validate() const;
};

void to_json(nlohmann::json& j, const ModelConfig& c);
void from_json(const nlohmann::json& j, ModelConfig& c);

std::string config_to_string(const ModelConfig& c);
ModelConfig config_from_string(const std::string& s, const std::string& where);

}  // namespace haptic
