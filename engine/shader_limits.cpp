#include "engine/shader_limits.h"

#include <map>
#include <optional>
#include <vector>

namespace hvk {

namespace {
// SPIR-V opcodes, decorations and enums read here (SPIR-V 1.0 specification, section 3).
enum : uint32_t {
  OpExecutionMode = 16, OpTypeBool = 20, OpTypeInt = 21, OpTypeFloat = 22, OpTypeVector = 23,
  OpTypeMatrix = 24, OpTypeArray = 28, OpTypeStruct = 30, OpTypePointer = 32, OpConstant = 43,
  OpConstantComposite = 44, OpSpecConstantTrue = 48, OpSpecConstantFalse = 49, OpSpecConstant = 50,
  OpSpecConstantComposite = 51, OpSpecConstantOp = 52, OpVariable = 59, OpDecorate = 71,
  OpIAdd = 128, OpISub = 130, OpIMul = 132, OpUDiv = 134, OpSDiv = 135,
  ModeLocalSize = 17, DecorationSpecId = 1, DecorationBuiltIn = 11, BuiltInWorkgroupSize = 25,
  StorageWorkgroup = 4,
};
}  // namespace

ShaderNeeds shader_needs(std::span<const uint32_t> w, std::span<const uint32_t> spec) {
  ShaderNeeds n;
  std::map<uint32_t, uint32_t> spec_id;               // result id -> SpecId
  std::map<uint32_t, std::optional<uint64_t>> value;  // scalar constants (after specialisation)
  std::map<uint32_t, std::optional<uint64_t>> size;   // type id -> bytes
  std::map<uint32_t, uint32_t> pointee;               // Workgroup pointer type -> pointee
  std::map<uint32_t, std::vector<uint32_t>> composite;
  uint32_t workgroup_builtin = 0;
  auto val = [&](uint32_t id) { auto it = value.find(id); return it == value.end() ? std::nullopt : it->second; };
  // Decorations come before the types and constants they name (the module layout rules).
  for (size_t i = 5; i < w.size();) {
    const uint32_t op = w[i] & 0xffff, len = w[i] >> 16;
    if (len == 0 || i + len > w.size()) break;
    const uint32_t* a = &w[i + 1];
    switch (op) {
      case OpExecutionMode:
        if (a[1] == ModeLocalSize && len >= 6) n.local[0] = a[2], n.local[1] = a[3], n.local[2] = a[4];
        break;
      case OpDecorate:
        if (a[1] == DecorationSpecId) spec_id[a[0]] = a[2];
        if (a[1] == DecorationBuiltIn && a[2] == BuiltInWorkgroupSize) workgroup_builtin = a[0];
        break;
      case OpTypeBool: size[a[0]] = 4; break;
      case OpTypeInt: case OpTypeFloat: size[a[0]] = a[1] / 8; break;
      case OpTypeVector: case OpTypeMatrix:
        size[a[0]] = size.count(a[1]) && size[a[1]] ? std::optional<uint64_t>(*size[a[1]] * a[2]) : std::nullopt;
        break;
      case OpTypeArray: {
        const auto e = size.count(a[1]) ? size[a[1]] : std::nullopt, l = val(a[2]);
        size[a[0]] = e && l ? std::optional<uint64_t>(*e * *l) : std::nullopt;
        break;
      }
      case OpTypeStruct: {  // shared structs are rare; their members summed (no padding)
        std::optional<uint64_t> s = 0;
        for (uint32_t k = 1; k + 1 < len; ++k) {
          const auto m = size.count(a[k]) ? size[a[k]] : std::nullopt;
          s = s && m ? std::optional<uint64_t>(*s + *m) : std::nullopt;
        }
        size[a[0]] = s;
        break;
      }
      case OpTypePointer:
        if (a[1] == StorageWorkgroup) pointee[a[0]] = a[2];
        break;
      case OpConstant: value[a[1]] = a[2]; break;
      case OpSpecConstant: {
        auto it = spec_id.find(a[1]);
        value[a[1]] = it != spec_id.end() && it->second < spec.size() ? spec[it->second] : a[2];
        break;
      }
      case OpSpecConstantTrue: case OpSpecConstantFalse: value[a[1]] = std::nullopt; break;
      case OpConstantComposite: case OpSpecConstantComposite:
        composite[a[1]].assign(a + 2, a + len - 1);
        break;
      case OpSpecConstantOp: {
        const auto x = len > 4 ? val(a[3]) : std::nullopt, y = len > 5 ? val(a[4]) : std::nullopt;
        std::optional<uint64_t> r;
        if (x && y) {
          if (a[2] == OpIAdd) r = uint32_t(*x + *y);
          else if (a[2] == OpISub) r = uint32_t(*x - *y);
          else if (a[2] == OpIMul) r = uint32_t(*x * *y);
          else if ((a[2] == OpUDiv || a[2] == OpSDiv) && *y) r = uint32_t(*x / *y);
        }
        value[a[1]] = r;
        break;
      }
      case OpVariable:
        if (a[2] == StorageWorkgroup && pointee.count(a[0])) {
          const auto s = size.count(pointee[a[0]]) ? size[pointee[a[0]]] : std::nullopt;
          if (s) n.shared_bytes += *s;
          else n.shared_known = false;
        }
        break;
      default: break;
    }
    i += len;
  }
  // local_size_x_id & co.: the WorkgroupSize built-in, a composite of (spec) constants, wins.
  if (auto it = composite.find(workgroup_builtin); workgroup_builtin && it != composite.end() && it->second.size() == 3)
    for (int d = 0; d < 3; ++d)
      if (const auto v = val(it->second[d])) n.local[d] = uint32_t(*v);
  return n;
}

std::string exceeded_limit(const std::string& shader, const ShaderNeeds& n, const VkPhysicalDeviceLimits& lim) {
  const uint64_t inv = uint64_t(n.local[0]) * n.local[1] * n.local[2];
  const std::string s = "shader " + shader + ": ";
  if (inv > lim.maxComputeWorkGroupInvocations)
    return s + "a workgroup of " + std::to_string(inv) + " invocations; the device's maxComputeWorkGroupInvocations is " +
           std::to_string(lim.maxComputeWorkGroupInvocations);
  for (int d = 0; d < 3; ++d)
    if (n.local[d] > lim.maxComputeWorkGroupSize[d])
      return s + "a workgroup " + std::to_string(n.local[d]) + " wide in dimension " + std::to_string(d) +
             "; the device's maxComputeWorkGroupSize[" + std::to_string(d) + "] is " +
             std::to_string(lim.maxComputeWorkGroupSize[d]);
  if (n.shared_bytes > lim.maxComputeSharedMemorySize)
    return s + std::to_string(n.shared_bytes) + " bytes of shared memory; the device's maxComputeSharedMemorySize is " +
           std::to_string(lim.maxComputeSharedMemorySize);
  return "";
}

}  // namespace hvk
