#include "model/io/config_yaml.h"

#include "model/io/array.h"

#include <yaml-cpp/yaml.h>

#include <vector>

namespace haptic {

void ConfigHints::override_with(const ConfigHints& over) {
  if (over.vit_heads) vit_heads = over.vit_heads;
  if (over.dec_heads) dec_heads = over.dec_heads;
  if (over.dec_dim_head) dec_dim_head = over.dec_dim_head;
  if (over.num_frames) num_frames = over.num_frames;
}

namespace {

std::optional<int> positive(const YAML::Node& root, const std::vector<std::string>& path,
                            const std::string& file) {
  YAML::Node n = YAML::Clone(root);
  std::string dotted;
  for (const auto& k : path) {
    dotted += (dotted.empty() ? "" : ".") + k;
    if (!n.IsMap()) return std::nullopt;
    YAML::Node next = n[k];
    if (!next) return std::nullopt;
    n = next;
  }
  int v = 0;
  try {
    v = n.as<int>();
  } catch (const YAML::Exception&) {
    throw InputError(file + ": " + dotted + " must be an integer");
  }
  if (v <= 0) throw InputError(file + ": " + dotted + " must be positive, got " + std::to_string(v));
  return v;
}

}  // namespace

ConfigHints read_config_yaml(const std::string& path) {
  YAML::Node root;
  try {
    root = YAML::LoadFile(path);
  } catch (const YAML::BadFile&) {
    throw InputError(path + ": cannot open the configuration file");
  } catch (const YAML::Exception& e) {
    throw InputError(path + ": not valid YAML (" + e.what() + ")");
  }
  ConfigHints h;
  h.source = path;
  h.vit_heads = positive(root, {"MODEL", "BACKBONE", "VIT", "num_heads"}, path);
  h.dec_heads = positive(root, {"MODEL", "MANO_HEAD", "TRANSFORMER_DECODER", "heads"}, path);
  h.dec_dim_head = positive(root, {"MODEL", "MANO_HEAD", "TRANSFORMER_DECODER", "dim_head"}, path);
  h.num_frames = positive(root, {"MODEL", "NUM_FRAMES"}, path);
  return h;
}

}  // namespace haptic
