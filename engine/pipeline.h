#pragma once
// Compute pipelines, created once and cached by (shader, specialisation constants). The driver's
// VkPipelineCache is persisted on disk between runs (HAPTIC_PIPELINE_CACHE names the file; empty
// turns it off), which removes most of the first-window cost on GPUs.
#include "engine/context.h"

#include <cstdint>
#include <map>
#include <memory>
#include <span>
#include <string>
#include <tuple>
#include <vector>

namespace hvk {

struct Pipeline {
  std::string name;
  VkDescriptorSetLayout set_layout = VK_NULL_HANDLE;
  VkPipelineLayout layout = VK_NULL_HANDLE;
  VkPipeline pipeline = VK_NULL_HANDLE;
  uint32_t bindings = 0;    // buffers 0..bindings-1, set 0
  uint32_t push_bytes = 0;  // push-constant block size
  // Bindings (bit i: binding i) the shader reads as uniform texel buffers (samplerBuffer), the
  // others are storage buffers. Lavapipe (Mesa 22.3) loads a storage buffer at per-lane
  // addresses one lane at a time, a texel buffer with one gather: 28 vs 2.7 ns per lane and
  // vec4 measured on one core.
  uint32_t texel_mask = 0;
};

class PipelineCache {
 public:
  // `disk_path` empty: no persistence. The default path comes from default_cache_path().
  PipelineCache(const Context& ctx, std::string disk_path);
  explicit PipelineCache(const Context& ctx);
  ~PipelineCache();
  PipelineCache(const PipelineCache&) = delete;
  PipelineCache& operator=(const PipelineCache&) = delete;

  // Spec constants get ids 0..n-1 in order, each 32 bits (floats bit-cast by the caller).
  const Pipeline& get(const std::string& name, std::span<const uint32_t> spirv, uint32_t bindings,
                      uint32_t push_bytes, std::span<const uint32_t> spec = {},
                      uint32_t texel_mask = 0);
  size_t size() const { return pipelines_.size(); }
  void save() const;

  // $HAPTIC_PIPELINE_CACHE, else $XDG_CACHE_HOME/haptic-vk/pipelines-<device>.bin, else under
  // $HOME/.cache; "" when none of them is set.
  static std::string default_cache_path(const Context& ctx);

 private:
  const Context& ctx_;
  std::string disk_path_;
  VkPipelineCache cache_ = VK_NULL_HANDLE;
  std::map<std::tuple<std::string, std::vector<uint32_t>, uint32_t, uint32_t, uint32_t>,
           std::unique_ptr<Pipeline>>
      pipelines_;
};

}  // namespace hvk
