#pragma once
// How many clips one network call may hold on a Vulkan device: every activation of a call is
// one storage buffer, and a buffer larger than the device's maxStorageBufferRange (128 MiB on
// lavapipe and some GPUs) cannot be bound, so grouping windows must stop below that.
#include "model/config.h"

#include <cstdint>
#include <string>

namespace haptic {

// The largest single device buffer a call needs per clip of T frames, in bytes, from the
// network's dimensions (model/network_vk.cpp, vit_vk.cpp, decoder_vk.cpp allocate these): the
// input images (crop and full frame), the ViT's widest activation (qkv, MLP or patch columns
// over both image sets) and the decoder's cross-attention keys and values.
uint64_t largest_buffer_per_clip(const ModelConfig& c, int T);

struct DeviceFit {
  int max_clips = 1 << 20;  // clips per call for grouping: what fits, at least 1
  int fits = 1 << 20;       // clips that fit the buffer limit (0: not even one)
  bool cpu_device = false;  // lavapipe or another CPU implementation
  uint64_t max_buffer = 0;  // the limit, bytes (0: no limit known: the cpu backend)
};

// The limits of the Vulkan device the network will run on (the same choice: `device_index`
// or the default): cpu_device and max_buffer. Call it before any hvk::Context exists: listing
// devices creates a Vulkan instance of its own, which (through the engine's global function
// pointers) breaks a context that is already alive.
DeviceFit probe_vulkan_device(int device_index);

// `limits` with max_clips and fits worked out for clips of T frames.
DeviceFit fit_clips(DeviceFit limits, const ModelConfig& c, int T);

}  // namespace haptic
