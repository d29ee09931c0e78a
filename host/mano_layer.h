#pragma once
// The MANO layer alone on given rotations and betas (SPEC §2, §5): what `haptic mano` and the
// library's haptic_vk::mano compute, on either backend.
#include "model/io/array.h"
#include "model/mano/mano_model.h"

#include <cstdint>
#include <string>
#include <vector>

namespace haptic {

struct ManoInputs {
  int64_t N = 0;
  std::vector<float> R;      // (N, J, 3, 3): global_orient then hand_pose, per hand
  std::vector<float> betas;  // (N, nb)
};

// global_orient (N,1,3,3), hand_pose (N,J-1,3,3) and betas (N,nb) of `in`, any float dtype;
// InputError naming `where`, the array and the expected shape otherwise.
ManoInputs mano_inputs(const ManoModel& model, const ArrayMap& in, const std::string& where);

// vertices (N,V,3) and joints (N,K,3), float32; backend "vulkan" or "cpu" (already resolved).
ArrayMap run_mano_layer(const ManoModel& model, const ManoInputs& in, const std::string& backend);

}  // namespace haptic
