#pragma once
// What the official config.yaml (written beside a released checkpoint) tells that tensor
// shapes cannot: head counts and the training window. Read with yaml-cpp.
#include <optional>
#include <string>

namespace haptic {

// Each field is set only when its source had it; `source` names where each came from.
struct ConfigHints {
  std::optional<int> vit_heads;     // MODEL.BACKBONE.VIT.num_heads (absent in the official file)
  std::optional<int> dec_heads;     // MODEL.MANO_HEAD.TRANSFORMER_DECODER.heads
  std::optional<int> dec_dim_head;  // MODEL.MANO_HEAD.TRANSFORMER_DECODER.dim_head
  std::optional<int> num_frames;    // MODEL.NUM_FRAMES
  std::string source;
  // Fields set in `over` replace ours.
  void override_with(const ConfigHints& over);
};

// Throws InputError naming the file and the key when the file is unreadable or a present key
// is not a positive integer.
ConfigHints read_config_yaml(const std::string& path);

}  // namespace haptic
