#pragma once
// The readout on the CPU (SPEC §1): four linear heads added to the init buffers, 6D ->
// rotation, and the crop / full-frame camera translations.
#include "model/config.h"
#include "model/io/weights.h"
#include "model/network_io.h"
#include "model/ref/ref_weights.h"

#include <vector>

namespace haptic::ref {

class HeadsRef {
 public:
  explicit HeadsRef(const Weights& w);
  // token (N, D) -> every NetOutputs field but the features and the hand-model outputs.
  void run(const std::vector<float>& token, int N, NetOutputs& out) const;

 private:
  DecoderConfig c_;
  float focal_ = 0;
  int image_size_ = 0;
  Linear pose_, shape_, cam_, aux_;
  std::vector<float> init_pose_, init_betas_, init_cam_, init_aux_;
};

}  // namespace haptic::ref
