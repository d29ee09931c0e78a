#include "host/backend_choice.h"

#include "engine/context.h"
#include "model/io/array.h"

#include <cstdio>
#include <cstdlib>
#include <exception>

namespace haptic {

BackendChoice choose_backend(const std::string& requested, int device_index) {
  if (requested == "vulkan" || requested == "cpu") return {requested, "as asked by --backend " + requested};
  if (requested != "auto")
    throw InputError("--backend " + requested + ": expected auto, vulkan or cpu");
  std::vector<hvk::DeviceInfo> devs;
  try {
    devs = hvk::Context::list_devices();
  } catch (const std::exception& e) {
    return {"cpu", std::string("auto: no usable Vulkan (") + e.what() + ")"};
  }
  if (devs.empty()) return {"cpu", "auto: no Vulkan device found"};
  const char* env = std::getenv("HAPTIC_VK_DEVICE");
  const bool picked = device_index >= 0 || (env && *env);
  hvk::ContextOptions o;
  if (device_index >= 0) o.device_index = uint32_t(device_index);
  uint32_t i = 0;
  try {
    i = hvk::Context::choose_device(devs, o);
  } catch (const std::exception& e) {
    throw InputError(e.what());
  }
  const hvk::DeviceInfo& d = devs[i];
  if (picked)
    return {"vulkan", "auto: Vulkan device " + std::to_string(i) + " (" + d.name + ", " + d.type +
                          ") as chosen by " + (device_index >= 0 ? "--device" : "HAPTIC_VK_DEVICE")};
  if (d.type == "cpu")
    return {"cpu", "auto: the only Vulkan device" + std::string(devs.size() > 1 ? "s are CPU devices (" : " is a CPU device (") +
                       d.name + "); the CPU path runs the network about 10x faster there "
                       "(--backend vulkan to use it anyway)"};
  return {"vulkan", "auto: Vulkan device " + std::to_string(i) + " (" + d.name + ", " + d.type + " GPU)"};
}

BackendChoice resolve_backend(std::string& backend, int device_index, bool quiet) {
  const bool was_auto = backend == "auto";
  BackendChoice c = choose_backend(backend, device_index);
  backend = c.backend;
  if (was_auto && !quiet) std::fprintf(stderr, "haptic: backend %s (%s)\n", c.backend.c_str(), c.why.c_str());
  return c;
}

}  // namespace haptic
