#pragma once
// Which backend a command runs on when the user leaves `--backend` at its default, `auto`.
// One function for every command (run, batch, demo, forward, mano, and `haptic detect` later),
// so they all decide alike and say why:
//   - a Vulkan device that is a GPU (discrete, integrated or virtual) -> vulkan;
//   - only CPU implementations of Vulkan (lavapipe, SwiftShader: VK_PHYSICAL_DEVICE_TYPE_CPU)
//     -> cpu: the CPU path runs the same network ~10x faster there (issue 15: 3.5 s against
//     36.6 s for a 42-frame clip on lavapipe);
//   - no Vulkan loader or no device at all -> cpu;
//   - `--device N` (or HAPTIC_VK_DEVICE) names a device: vulkan on it, whatever its type, since
//     the user picked it.
// An explicit `--backend vulkan` or `--backend cpu` is taken as it is.
#include <string>

namespace haptic {

// The option's help text and default, shared by every command that has --backend.
inline constexpr const char* kBackendHelp =
    "auto (default: vulkan on a GPU, cpu when the only Vulkan devices are CPU devices such as "
    "lavapipe, or there is none), vulkan or cpu";

struct BackendChoice {
  std::string backend;  // "vulkan" or "cpu"
  std::string why;      // one sentence for the user and summary.json
};

// `requested`: "auto", "vulkan" or "cpu"; `device_index` >= 0 when --device was given. Must be
// called before any hvk::Context exists (listing devices makes a Vulkan instance of its own).
BackendChoice choose_backend(const std::string& requested, int device_index);

// choose_backend, with the choice printed on stderr ("haptic: backend cpu: ...") unless quiet
// or asked for explicitly; `backend` is replaced by the chosen one.
BackendChoice resolve_backend(std::string& backend, int device_index, bool quiet);

}  // namespace haptic
