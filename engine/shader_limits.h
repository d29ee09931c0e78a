#pragma once
// What a compute shader asks of the device, read from its SPIR-V after specialisation: the
// workgroup size and the shared (Workgroup storage class) memory. PipelineCache checks both
// against the device's limits before it creates a pipeline, so a kernel that does not fit fails
// with the limit's name and both values instead of undefined behaviour in the driver.
#include "engine/vk.h"

#include <cstdint>
#include <span>
#include <string>

namespace hvk {

struct ShaderNeeds {
  uint32_t local[3] = {1, 1, 1};
  uint64_t shared_bytes = 0;
  bool shared_known = true;  // false: an array length the reader cannot evaluate (not checked)
};

// `spec`: the values of spec constants 0..n-1, as PipelineCache::get passes them.
ShaderNeeds shader_needs(std::span<const uint32_t> spirv, std::span<const uint32_t> spec);

// "" when the needs fit, else the first limit exceeded, e.g. "shader attention: a workgroup of
// 512 invocations; the device's maxComputeWorkGroupInvocations is 256".
std::string exceeded_limit(const std::string& shader, const ShaderNeeds& n, const VkPhysicalDeviceLimits& lim);

}  // namespace hvk
