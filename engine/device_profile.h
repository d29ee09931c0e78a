#pragma once
// What the engine pretends about a device, so that paths a CPU Vulkan device would never take
// can run (and be tested) on one. Read once from the environment unless the caller gives one
// (hvk::ContextOptions::profile):
//
//   HAPTIC_VK_PROFILE=gpu   a CPU device takes every choice a discrete GPU takes: the kernels
//                           shaped for GPUs (DeviceInfo::cpu_kernels false), device memory never
//                           mapped (uploads and readbacks through staging), GPU batch sizes
//                           (host/batch: clips per call), a compute-only queue family where
//                           the device has one. `native` (or unset): the device as it is.
//   HAPTIC_VK_DISABLE=f16,coop,subgroup,texels | all
//                           switches features off as if the device lacked them, to force their
//                           fallbacks (like llama.cpp's GGML_VK_DISABLE_*):
//                             f16       shaderFloat16 and 16-bit storage (fp16 weights are then
//                                       read as packed 32-bit words, as every kernel can; no
//                                       cooperative matrix, which needs fp16)
//                             coop      the cooperative-matrix matmul
//                             subgroup  subgroup arithmetic (layernorm_rows)
//                             texels    uniform texel buffers (every op binds storage buffers)
#include <string>

namespace hvk {

struct DeviceInfo;

struct DeviceProfile {
  bool gpu = false;
  bool no_f16 = false, no_coop = false, no_subgroup = false, no_texels = false;

  // From HAPTIC_VK_PROFILE and HAPTIC_VK_DISABLE; throws hvk::Error naming the variable, the
  // value and what is allowed.
  static DeviceProfile from_env();
  // The same rules on explicit values (nullptr: unset).
  static DeviceProfile parse(const char* profile, const char* disable);

  // "native", "gpu", "gpu; off: f16, texels", "native; off: subgroup".
  std::string describe() const;
  bool any_off() const { return no_f16 || no_coop || no_subgroup || no_texels; }
};

// `d` as the profile shows it: features switched off, cpu_kernels and profile set.
void apply_profile(const DeviceProfile& p, DeviceInfo& d);

}  // namespace hvk
