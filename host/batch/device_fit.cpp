#include "host/batch/device_fit.h"

#include "engine/context.h"

#include <algorithm>

namespace haptic {

uint64_t largest_buffer_per_clip(const ModelConfig& c, int T) {
  const uint64_t f = sizeof(float), n = uint64_t(T), L = uint64_t(c.vit.tokens());
  const uint64_t images = 2 * n * 3 * uint64_t(c.image_size) * uint64_t(c.image_size) * f;
  const uint64_t vit_width = std::max({uint64_t(3) * c.vit.embed_dim, uint64_t(c.vit.mlp_dim),
                                       uint64_t(3) * c.vit.patch * c.vit.patch});
  const uint64_t vit = 2 * n * L * vit_width * f;
  const uint64_t dec = n * std::max(L * 2 * uint64_t(c.dec.inner()), uint64_t(c.dec.mlp_dim)) * f;
  return std::max({images, vit, dec});
}

DeviceFit probe_vulkan_device(int device_index) {
  DeviceFit fit;
  const auto devs = hvk::Context::list_devices();
  if (devs.empty()) return fit;
  hvk::ContextOptions o;
  if (device_index >= 0) o.device_index = uint32_t(device_index);
  const uint32_t i = hvk::Context::choose_device(devs, o);
  if (i >= devs.size()) return fit;
  fit.cpu_device = devs[i].cpu_kernels;
  fit.max_buffer = devs[i].max_storage_buffer_range;
  return fit;
}

DeviceFit fit_clips(DeviceFit fit, const ModelConfig& c, int T) {
  const uint64_t per_clip = largest_buffer_per_clip(c, T);
  if (fit.max_buffer && per_clip) {
    fit.fits = int(std::min<uint64_t>(fit.fits, fit.max_buffer / per_clip));
    fit.max_clips = std::max(1, fit.fits);
  }
  return fit;
}

}  // namespace haptic
