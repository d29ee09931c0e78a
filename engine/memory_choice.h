#pragma once
// Which Vulkan memory type each use of memory gets: a pure function of the device's memory
// properties (and, where VK_EXT_memory_budget is present, what each heap has left), so the rule
// can be tested against the tables of real devices (tests/data/vulkan_memory/) without them.
//
// Why it is not "the first type with the flags": on a discrete GPU without resizable BAR the
// first DEVICE_LOCAL|HOST_VISIBLE type lives in a ~256 MiB BAR heap, and a model of gigabytes
// put there does not fit. Device data belongs in the device's main (largest) device-local heap;
// host access goes through staging buffers in system memory unless mapping the main heap is free.
#include "engine/vk.h"

#include <cstdint>
#include <span>
#include <string>

namespace hvk {

enum class MemoryUse {
  device,    // weights and activations: the main device-local heap, mapped only where free
  upload,    // staging for host -> device copies: host-visible, coherent, outside the BAR
  readback,  // staging for device -> host copies: host-visible, coherent, host-cached if any
};

const char* memory_use_name(MemoryUse use);

struct MemoryRequest {
  MemoryUse use = MemoryUse::device;
  VkDeviceSize bytes = 0;
  uint32_t type_bits = ~0u;  // VkMemoryRequirements::memoryTypeBits of the buffer
  // Never map device memory, even where it is free (a GPU profile on a CPU device takes the
  // discrete GPU's path: device data unmapped, every transfer through staging).
  bool forbid_device_mapping = false;
};

struct MemoryChoice {
  bool fits = false;
  uint32_t type = 0;  // index into memoryTypes (meaningful when a type was found)
  uint32_t heap = 0;
  bool map = false;   // the host reads and writes this memory directly
  VkDeviceSize needed = 0;
  VkDeviceSize available = 0;  // what the heap holds: its budget left, else its size
  bool from_budget = false;    // `available` came from VK_EXT_memory_budget
  // Set when !fits: what was needed and what the device has, for the one error message.
  std::string why;
};

// `available` holds, per heap, the bytes this process may still allocate (heapBudget minus
// heapUsage of VK_EXT_memory_budget, less what was allocated since); empty when unknown, in
// which case a heap's size is the limit.
MemoryChoice choose_memory(const VkPhysicalDeviceMemoryProperties& props,
                           std::span<const VkDeviceSize> available, const MemoryRequest& request);

}  // namespace hvk
