#pragma once
// One Vulkan instance, one physical device, one compute queue. The device is chosen by type
// (discrete, then integrated, then virtual, then CPU) unless an index is given by the caller or
// by HAPTIC_VK_DEVICE.
#include "engine/device_profile.h"
#include "engine/vk.h"

#include <array>
#include <atomic>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace hvk {

struct DeviceInfo {
  uint32_t index = 0;
  std::string name;
  std::string type;  // "discrete", "integrated", "virtual", "cpu", "other"
  std::string driver;
  // Kernels shaped for a CPU device (lanes, rows, mano_skin_lp): a CPU device unless the GPU
  // profile is on (engine/device_profile.h). Every kernel choice asks this, never `type`.
  bool cpu_kernels = false;
  std::string profile = "native";  // DeviceProfile::describe() of the profile applied
  uint32_t api_version = 0;
  bool storage_16bit = false;    // storageBuffer16BitAccess
  bool shader_float16 = false;   // shaderFloat16
  bool cooperative_matrix = false;  // VK_KHR_cooperative_matrix advertised
  // VK_NV_cooperative_matrix usable by kernels/matmul_coop.comp: fp16 A and B with fp32 C at
  // 16×16×16 and subgroup scope, a subgroup of 32, and the Vulkan memory model. (Debian's
  // Vulkan headers 1.3.239 and glslang 12 predate the KHR extension, so the NV form is the one
  // we can compile; NVIDIA drivers offer both.)
  bool coop_matmul_f16 = false;
  uint32_t subgroup_size = 0;
  // Subgroup arithmetic (subgroupAdd, ...) in compute shaders: kernels/layernorm_rows.comp.
  bool subgroup_arithmetic = false;
  // Every texel format the kernels read (R32F, RGBA32F, R16F, RGBA16F) usable as a uniform
  // texel buffer; without it no op binds texels (ops::Gpu::texels_fit).
  bool texel_buffers = false;
  uint32_t max_texel_elements = 0;  // maxTexelBufferElements
  uint32_t max_shared_memory = 0;   // maxComputeSharedMemorySize, bytes
  uint32_t max_workgroup_invocations = 0;
  uint64_t max_storage_buffer_range = 0;
  uint64_t device_local_bytes = 0;  // sum of device-local heaps
  uint64_t host_bytes = 0;          // sum of other heaps
  bool timestamps = false;
  float timestamp_period_ns = 0.f;
};

struct ContextOptions {
  std::optional<uint32_t> device_index;  // else HAPTIC_VK_DEVICE, else by type
  std::optional<bool> validate;          // else HAPTIC_VK_VALIDATE=1
  // Never map device memory, even where it is free (the GPU profile's choice on a CPU device):
  // device data stays unmapped and every transfer goes through staging.
  bool forbid_device_mapping = false;
  // Else DeviceProfile::from_env(). The GPU profile also forbids device mapping.
  std::optional<DeviceProfile> profile;
};

// Messages the validation layer reported (warnings and errors) since the process started.
uint64_t validation_message_count();

class Context {
 public:
  explicit Context(const ContextOptions& options = {});
  ~Context();
  Context(const Context&) = delete;
  Context& operator=(const Context&) = delete;

  // Every device the loader reports, without creating a logical device, as the profile shows
  // them (default: the environment's).
  static std::vector<DeviceInfo> list_devices();
  static std::vector<DeviceInfo> list_devices(const DeviceProfile& profile);
  // The index list_devices() would pick under these options.
  static uint32_t choose_device(const std::vector<DeviceInfo>& devices,
                                const ContextOptions& options);

  VkInstance instance() const { return instance_; }
  VkPhysicalDevice physical() const { return physical_; }
  VkDevice device() const { return device_; }
  VkQueue queue() const { return queue_; }
  uint32_t queue_family() const { return queue_family_; }
  const DeviceInfo& info() const { return info_; }
  const VkPhysicalDeviceLimits& limits() const { return limits_; }
  const VkPhysicalDeviceMemoryProperties& memory() const { return memory_; }
  bool validating() const { return validating_; }
  bool forbid_device_mapping() const { return forbid_device_mapping_; }

  // Per heap, the bytes this context may still allocate: VK_EXT_memory_budget's budget less
  // usage, read once when the device opened, less what Blocks allocated since. Empty when the
  // device has no budget extension (then a heap's size is the only limit).
  std::vector<VkDeviceSize> heap_available() const;
  // Blocks report their allocations here, so heap_available() stays current.
  void count_allocation(uint32_t heap, VkDeviceSize bytes, bool freed) const;

  // A resettable command pool on the compute queue with one primary buffer in it (the caller
  // destroys the pool, which frees the buffer).
  void create_command_buffer(VkCommandPool* pool, VkCommandBuffer* cmd) const;

  // Submits a recorded command buffer and waits for it to finish.
  void submit_and_wait(VkCommandBuffer cmd) const;

 private:
  VkInstance instance_ = VK_NULL_HANDLE;
  VkDebugUtilsMessengerEXT messenger_ = VK_NULL_HANDLE;
  VkPhysicalDevice physical_ = VK_NULL_HANDLE;
  VkDevice device_ = VK_NULL_HANDLE;
  VkQueue queue_ = VK_NULL_HANDLE;
  VkFence fence_ = VK_NULL_HANDLE;
  uint32_t queue_family_ = 0;
  DeviceInfo info_;
  VkPhysicalDeviceLimits limits_{};
  VkPhysicalDeviceMemoryProperties memory_{};
  bool validating_ = false;
  bool forbid_device_mapping_ = false;
  std::vector<VkDeviceSize> budget_at_open_;  // per heap; empty without VK_EXT_memory_budget
  mutable std::array<std::atomic<VkDeviceSize>, VK_MAX_MEMORY_HEAPS> allocated_{};
};

}  // namespace hvk
