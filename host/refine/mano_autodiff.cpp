#include "host/refine/mano_autodiff.h"

#include <cmath>

namespace haptic::refine {

ManoJointsBasis make_joints_basis(const ref::ManoRef& mano, const float* betas) {
  const ManoModel& m = mano.model();
  ManoJointsBasis b;
  b.J = m.J;
  b.K = m.num_out_joints();
  b.P = m.P();
  b.tips = static_cast<int>(m.fingertips.size());
  b.parents = m.parents;
  b.joint_map = m.joint_map;
  const auto& jt = mano.joint_template();
  const auto& js = mano.joint_shapedirs();
  b.rest.assign(size_t(m.J) * 3, 0.0);
  for (int j = 0; j < m.J; ++j)
    for (int c = 0; c < 3; ++c) {
      double s = jt[size_t(j) * 3 + c];
      for (int k = 0; k < m.nb; ++k) s += js[(size_t(j) * 3 + c) * m.nb + k] * double(betas[k]);
      b.rest[size_t(j) * 3 + c] = s;
    }
  b.tip_shaped.assign(size_t(b.tips) * 3, 0.0);
  b.tip_posedirs.assign(size_t(b.tips) * 3 * b.P, 0.0);
  b.tip_weights.assign(size_t(b.tips) * m.J, 0.0);
  const size_t stride = size_t(m.V) * 3;
  for (int i = 0; i < b.tips; ++i) {
    const size_t v = size_t(m.fingertips[size_t(i)]);
    for (int c = 0; c < 3; ++c) {
      double s = m.v_template[v * 3 + c];
      for (int k = 0; k < m.nb; ++k) s += double(m.shapedirs[(v * 3 + c) * m.nb + k]) * double(betas[k]);
      b.tip_shaped[size_t(i) * 3 + c] = s;
      for (int p = 0; p < b.P; ++p)
        b.tip_posedirs[(size_t(i) * 3 + c) * b.P + p] = m.posedirs[size_t(p) * stride + v * 3 + c];
    }
    for (int j = 0; j < m.J; ++j) b.tip_weights[size_t(i) * m.J + j] = m.lbs_weights[v * m.J + j];
  }
  double len = 0;
  for (int j = 1; j < m.J; ++j) {
    const int p = m.parents[size_t(j)];
    double d2 = 0;
    for (int c = 0; c < 3; ++c) {
      const double d = b.rest[size_t(j) * 3 + c] - b.rest[size_t(p) * 3 + c];
      d2 += d * d;
    }
    len += std::sqrt(d2);
  }
  b.mean_bone_length = m.J > 1 ? len / (m.J - 1) : 0.0;
  return b;
}

}  // namespace haptic::refine
