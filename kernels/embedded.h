#pragma once
// The SPIR-V of every shader in kernels/, embedded at build time.
#include <cstddef>
#include <cstdint>
#include <span>
#include <string_view>

namespace haptic::kernels {

struct Spirv {
  const char* name;
  const uint32_t* words;
  size_t count;
  std::span<const uint32_t> code() const { return {words, count}; }
};

// Every embedded shader, in the order shaders.cmake lists them.
std::span<const Spirv> all();

// The shader called `name` (as in shaders.cmake); throws std::out_of_range naming it if absent.
const Spirv& get(std::string_view name);

}  // namespace haptic::kernels
