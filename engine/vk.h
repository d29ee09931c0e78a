#pragma once
// Vulkan through volk (no link-time dependency on the loader), plus the error type every engine
// call throws.
#include <volk.h>

#include <stdexcept>
#include <string>

namespace hvk {

struct Error : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// An allocation the device's heap (or its budget) cannot hold: a caller may retry with less
// (haptic batch halves its call); the message names what was needed and what the heap has.
struct OutOfDeviceMemory : Error {
  using Error::Error;
};

const char* result_name(VkResult r);

[[noreturn]] void fail(VkResult r, const char* call, const char* file, int line);

}  // namespace hvk

#define HVK_CHECK(call)                                               \
  do {                                                                \
    VkResult hvk_r_ = (call);                                         \
    if (hvk_r_ != VK_SUCCESS) ::hvk::fail(hvk_r_, #call, __FILE__, __LINE__); \
  } while (0)
