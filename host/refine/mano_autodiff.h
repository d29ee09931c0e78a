#pragma once
// MANO's output joints (SPEC §2) templated on the scalar, so Ceres' Jets differentiate them.
// Refinement keeps the shape fixed, so everything that depends on the betas alone (rest
// joints, the shaped fingertip vertices) is folded into constants once; per evaluation only
// forward kinematics and the skinning of the fingertip vertices remain: the output joints are
// the J posed joints and a handful of vertices, never the whole mesh.
#include "model/ref/mano_ref.h"

#include <cstdint>
#include <vector>

namespace haptic::refine {

// The constants of the joint forward for one shape.
struct ManoJointsBasis {
  int J = 0, K = 0, P = 0, tips = 0;
  std::vector<int32_t> parents;    // (J)
  std::vector<int32_t> joint_map;  // (K) into posed joints ++ fingertips
  std::vector<double> rest;        // (J, 3) rest joints for these betas
  std::vector<double> tip_shaped;  // (tips, 3) fingertip vertices with the shape blend applied
  std::vector<double> tip_posedirs;  // (tips * 3, P): pose-corrective rows of those vertices
  std::vector<double> tip_weights;   // (tips, J) skinning weights
  double mean_bone_length = 0;       // mean |rest[j] - rest[parent j]| over non-root joints
};

// Uses the joint regressor that `mano` folded (joint_template, joint_shapedirs), so the rest
// joints agree with ManoRef::forward to rounding. betas: (nb).
ManoJointsBasis make_joints_basis(const ref::ManoRef& mano, const float* betas);

// R: (J, 3, 3) row-major rotations (R[0] the global orientation). out: (K, 3) output joints in
// the MANO frame and the model's output order (OpenPose for MANO).
template <class T>
void mano_joints(const ManoJointsBasis& b, const T* R, T* out) {
  const int J = b.J;
  std::vector<T> Gr(size_t(J) * 9), Gt(size_t(J) * 3);
  for (int j = 0; j < J; ++j) {
    const T* Rj = R + size_t(j) * 9;
    const int p = b.parents[size_t(j)];
    if (p < 0) {
      for (int e = 0; e < 9; ++e) Gr[size_t(j) * 9 + e] = Rj[e];
      for (int c = 0; c < 3; ++c) Gt[size_t(j) * 3 + c] = T(b.rest[size_t(j) * 3 + c]);
      continue;
    }
    const T* Pr = &Gr[size_t(p) * 9];
    const T* Pt = &Gt[size_t(p) * 3];
    const double d[3] = {b.rest[size_t(j) * 3] - b.rest[size_t(p) * 3],
                         b.rest[size_t(j) * 3 + 1] - b.rest[size_t(p) * 3 + 1],
                         b.rest[size_t(j) * 3 + 2] - b.rest[size_t(p) * 3 + 2]};
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c)
        Gr[size_t(j) * 9 + r * 3 + c] = Pr[r * 3] * Rj[c] + Pr[r * 3 + 1] * Rj[3 + c] + Pr[r * 3 + 2] * Rj[6 + c];
      Gt[size_t(j) * 3 + r] = Pt[r] + Pr[r * 3] * d[0] + Pr[r * 3 + 1] * d[1] + Pr[r * 3 + 2] * d[2];
    }
  }

  // Pose feature (R[j] - I for j >= 1), then each fingertip: corrected rest position, skinned
  // by the blend of the world transforms with their rest joint removed.
  std::vector<T> pf(size_t(b.P));
  for (int j = 1; j < J; ++j)
    for (int e = 0; e < 9; ++e) pf[size_t(j - 1) * 9 + e] = R[size_t(j) * 9 + e] - T(e % 4 == 0 ? 1.0 : 0.0);
  std::vector<T> tips(size_t(b.tips) * 3);
  for (int i = 0; i < b.tips; ++i) {
    T vp[3];
    for (int c = 0; c < 3; ++c) {
      T s(b.tip_shaped[size_t(i) * 3 + c]);
      const double* row = &b.tip_posedirs[(size_t(i) * 3 + c) * b.P];
      for (int p = 0; p < b.P; ++p)
        if (row[p] != 0.0) s += row[p] * pf[size_t(p)];
      vp[c] = s;
    }
    T acc[3] = {T(0.0), T(0.0), T(0.0)};
    for (int j = 0; j < J; ++j) {
      const double w = b.tip_weights[size_t(i) * J + j];
      if (w == 0.0) continue;
      const T* Rw = &Gr[size_t(j) * 9];
      const T* tw = &Gt[size_t(j) * 3];
      const double* jr = &b.rest[size_t(j) * 3];
      for (int r = 0; r < 3; ++r) {
        // A_j v = R_w (v - rest_j) + t_w
        const T x = Rw[r * 3] * (vp[0] - jr[0]) + Rw[r * 3 + 1] * (vp[1] - jr[1]) + Rw[r * 3 + 2] * (vp[2] - jr[2]) + tw[r];
        acc[r] += w * x;
      }
    }
    for (int c = 0; c < 3; ++c) tips[size_t(i) * 3 + c] = acc[c];
  }

  for (int k = 0; k < b.K; ++k) {
    const int src = b.joint_map[size_t(k)];
    const T* s = src < J ? &Gt[size_t(src) * 3] : &tips[size_t(src - J) * 3];
    for (int c = 0; c < 3; ++c) out[size_t(k) * 3 + c] = s[c];
  }
}

}  // namespace haptic::refine
