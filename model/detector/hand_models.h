#pragma once
// The two MediaPipe Hands networks as the tracker sees them: raw model outputs for a batch of
// already-warped input tensors. The tracker does every pre- and post-processing
// step itself, so a backend (the TFLite graph executor on Vulkan or on the CPU, or a test's fake)
// only runs the networks.
#include <array>
#include <span>
#include <string>
#include <vector>

namespace haptic::detect {

// palm_detection_{full,lite}.tflite outputs for one image.
struct PalmRaw {
  std::vector<float> regressors;  // Identity: 2016*18, row-major (anchor, coordinate)
  std::vector<float> logits;      // Identity_1: 2016 score logits (before the sigmoid)
};

// hand_landmark_{full,lite}.tflite outputs for one crop.
struct LandmarkRaw {
  std::array<float, 63> xyz;  // Identity: 21 x (x, y, z) in 224-px units of the crop
  float presence;             // Identity_1: the model's sigmoid output
  float handedness;           // Identity_2: the model's sigmoid output (> 0.5: right hand in
                              // un-mirrored video, DETECTOR.md §6)
  std::array<float, 63> world;  // Identity_3: 21 x (x, y, z) in metres
};

class HandModels {
 public:
  virtual ~HandModels() = default;
  // n images, each 192x192x3 RGB in [0,1], NHWC contiguous
  virtual std::vector<PalmRaw> palm(std::span<const float> images, int n) = 0;
  // n crops, each 224x224x3 RGB in [0,1], NHWC contiguous
  virtual std::vector<LandmarkRaw> landmarks(std::span<const float> crops, int n) = 0;
  // Images per palm() call worth running together: 1 where a batch costs as much per image as
  // single calls (the CPU path, CPU Vulkan devices), more on a GPU.
  virtual int preferred_palm_batch() const { return 1; }
  // Where the networks run, for messages and summary.json.
  virtual std::string device_name() const { return "unnamed models"; }
};

}  // namespace haptic::detect
