#pragma once
// MANO linear blend skinning (SPEC §2) on the CPU, for a batch: the reference the GPU kernel is
// checked against, and the CPU backend. It is split the way the GPU runs it:
//   per item (serial, tiny): rest joints, pose feature, forward kinematics -> A (J, 4, 4);
//   per vertex (parallel):   blend shapes, pose correctives, skinning by A.
// Joint regression is folded into the model once (J_regressor · v_template and
// J_regressor · shapedirs), so the per-item stage never loops over vertices.
#include "model/mano/mano_model.h"

#include <vector>

namespace haptic::ref {

struct ManoOutput {
  int N = 0;
  std::vector<float> vertices;  // (N, V, 3)
  std::vector<float> joints;    // (N, joint_map.size(), 3), the model's output order (OpenPose)
  std::vector<float> joints16;  // (N, J, 3) posed joints, MANO order
  // Intermediates, filled only when asked for (tests compare them with the fixtures).
  std::vector<float> v_shaped;      // (N, V, 3)
  std::vector<float> j_rest;        // (N, J, 3)
  std::vector<float> pose_feature;  // (N, 9*(J-1))
  std::vector<float> v_posed;       // (N, V, 3)
  std::vector<float> A;             // (N, J, 4, 4) skinning transforms, row-major
};

class ManoRef {
 public:
  explicit ManoRef(const ManoModel& model);

  // R: (N, J, 3, 3) row-major rotations (R[0] the global orientation); betas: (N, nb).
  ManoOutput forward(const float* R, const float* betas, int N, bool intermediates = false) const;

  const ManoModel& model() const { return m_; }
  // (J, 3) and (J, 3, nb): the rest joints of the template and their shape basis.
  const std::vector<double>& joint_template() const { return j_template_; }
  const std::vector<double>& joint_shapedirs() const { return j_shapedirs_; }

 private:
  ManoModel m_;
  std::vector<double> j_template_, j_shapedirs_;
};

}  // namespace haptic::ref
