// Uses the installed library through its public header only: lists the Vulkan devices and
// checks that a missing weights file is the documented InputError naming the file.
#include <haptic_vk/api.h>

#include <cstdio>
#include <string>

int main() {
  const auto devices = haptic_vk::devices();
  std::printf("api_consumer: %zu Vulkan device(s)\n", devices.size());
  try {
    haptic_vk::Model m({.weights = "no_such_weights.safetensors", .backend = "cpu"});
  } catch (const haptic_vk::InputError& e) {
    const bool names_file = std::string(e.what()).find("no_such_weights.safetensors") != std::string::npos;
    std::printf("api_consumer: InputError: %s\n", e.what());
    return names_file ? 0 : 2;
  }
  std::printf("api_consumer: a missing weights file did not throw InputError\n");
  return 1;
}
