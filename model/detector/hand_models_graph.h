#pragma once
// The MediaPipe Hands networks (hand_models.h) run by the engine: the palm detector and the
// landmark model read from their TFLite files, planned once and executed by the CPU path
// (graph_cpu.h) or on a Vulkan device (graph_vk.h). A call runs its whole batch: on Vulkan one
// command buffer per call (a frame's palm pass; all of a frame's hands' landmark passes).
#include "engine/context.h"
#include "model/detector/hand_models.h"

#include <memory>
#include <string>

namespace haptic::detect {

enum class GraphBackend { Cpu, Vulkan };

struct HandModelsOptions {
  GraphBackend backend = GraphBackend::Cpu;
  std::string model = "full";  // "full" or "lite": palm_detection_<model>, hand_landmark_<model>
  std::string models_dir;      // --detector-models; empty: HAPTIC_MODELS, then the user cache
  hvk::ContextOptions device;  // Vulkan: which device (--device, HAPTIC_VK_DEVICE)
  int palm_batch = 1;          // images per palm call planned for (larger calls run in chunks)
  int landmark_batch = 2;      // crops per landmark call planned for (usually --max-hands)
};

// Throws InputError naming the model file and the fetch command when a file is missing or not
// the published one, and for an unknown model name.
std::unique_ptr<HandModels> make_hand_models(const HandModelsOptions& o);

}  // namespace haptic::detect
