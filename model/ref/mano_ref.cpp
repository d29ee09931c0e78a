#include "model/ref/mano_ref.h"

#include <Eigen/Dense>

namespace haptic::ref {

ManoRef::ManoRef(const ManoModel& model) : m_(model) {
  m_.validate();
  const int V = m_.V, J = m_.J, nb = m_.nb;
  j_template_.assign(size_t(J) * 3, 0.0);
  j_shapedirs_.assign(size_t(J) * 3 * nb, 0.0);
  for (int j = 0; j < J; ++j)
    for (int v = 0; v < V; ++v) {
      const double w = m_.J_regressor[size_t(j) * V + v];
      if (w == 0) continue;
      for (int c = 0; c < 3; ++c) {
        j_template_[j * 3 + c] += w * m_.v_template[size_t(v) * 3 + c];
        for (int b = 0; b < nb; ++b)
          j_shapedirs_[(size_t(j) * 3 + c) * nb + b] += w * m_.shapedirs[(size_t(v) * 3 + c) * nb + b];
      }
    }
}

ManoOutput ManoRef::forward(const float* R, const float* betas, int N, bool intermediates) const {
  const int V = m_.V, J = m_.J, nb = m_.nb, P = m_.P(), K = m_.num_out_joints();
  ManoOutput o;
  o.N = N;
  o.vertices.resize(size_t(N) * V * 3);
  o.joints.resize(size_t(N) * K * 3);
  o.joints16.resize(size_t(N) * J * 3);
  std::vector<double> A(size_t(N) * J * 12);  // 3x4 per joint: the bottom row is (0 0 0 1)
  std::vector<float> pf(size_t(N) * P);
  if (intermediates) {
    o.v_shaped.resize(o.vertices.size());
    o.v_posed.resize(o.vertices.size());
    o.j_rest.resize(size_t(N) * J * 3);
    o.A.resize(size_t(N) * J * 16);
  }

  // Per item: rest joints, pose feature, forward kinematics.
#pragma omp parallel for schedule(static)
  for (int n = 0; n < N; ++n) {
    const float* Rn = R + size_t(n) * J * 9;
    const float* bn = betas + size_t(n) * nb;
    std::vector<Eigen::Vector3d> jr(J);
    for (int j = 0; j < J; ++j)
      for (int c = 0; c < 3; ++c) {
        double s = j_template_[j * 3 + c];
        for (int b = 0; b < nb; ++b) s += j_shapedirs_[(size_t(j) * 3 + c) * nb + b] * bn[b];
        jr[j][c] = s;
      }
    for (int j = 1; j < J; ++j)
      for (int e = 0; e < 9; ++e)
        pf[size_t(n) * P + (j - 1) * 9 + e] = Rn[j * 9 + e] - ((e % 4 == 0) ? 1.f : 0.f);

    std::vector<Eigen::Matrix4d> G(J);
    for (int j = 0; j < J; ++j) {
      Eigen::Matrix4d L = Eigen::Matrix4d::Identity();
      for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 3; ++c) L(r, c) = Rn[j * 9 + r * 3 + c];
      const int p = m_.parents[j];
      L.block<3, 1>(0, 3) = p < 0 ? jr[j] : Eigen::Vector3d(jr[j] - jr[p]);
      G[j] = p < 0 ? L : Eigen::Matrix4d(G[p] * L);
    }
    for (int j = 0; j < J; ++j) {
      Eigen::Vector3d t = G[j].block<3, 1>(0, 3);
      Eigen::Vector3d ta = t - G[j].block<3, 3>(0, 0) * jr[j];
      for (int r = 0; r < 3; ++r) {
        for (int c = 0; c < 3; ++c) A[(size_t(n) * J + j) * 12 + r * 4 + c] = G[j](r, c);
        A[(size_t(n) * J + j) * 12 + r * 4 + 3] = ta[r];
        o.joints16[(size_t(n) * J + j) * 3 + r] = static_cast<float>(t[r]);
      }
      if (intermediates) {
        float* An = &o.A[(size_t(n) * J + j) * 16];
        for (int e = 0; e < 12; ++e) An[e] = static_cast<float>(A[(size_t(n) * J + j) * 12 + e]);
        An[12] = An[13] = An[14] = 0.f;
        An[15] = 1.f;
        for (int c = 0; c < 3; ++c) o.j_rest[(size_t(n) * J + j) * 3 + c] = static_cast<float>(jr[j][c]);
      }
    }
  }

  // Per vertex: blend shapes, pose correctives, skinning.
  const int64_t total = int64_t(N) * V;
#pragma omp parallel for schedule(static)
  for (int64_t nv = 0; nv < total; ++nv) {
    const int n = static_cast<int>(nv / V), v = static_cast<int>(nv % V);
    const float* bn = betas + size_t(n) * nb;
    const float* pn = pf.data() + size_t(n) * P;
    double vs[3], vp[3];
    for (int c = 0; c < 3; ++c) {
      double s = m_.v_template[size_t(v) * 3 + c];
      const float* sd = &m_.shapedirs[(size_t(v) * 3 + c) * nb];
      for (int b = 0; b < nb; ++b) s += double(sd[b]) * bn[b];
      vs[c] = s;
      double q = 0;
      const size_t col = size_t(v) * 3 + c, stride = size_t(V) * 3;
      for (int p = 0; p < P; ++p) q += double(pn[p]) * m_.posedirs[p * stride + col];
      vp[c] = s + q;
    }
    double T[12] = {};
    const float* w = &m_.lbs_weights[size_t(v) * J];
    const double* An = &A[size_t(n) * J * 12];
    for (int j = 0; j < J; ++j) {
      if (w[j] == 0.f) continue;
      for (int e = 0; e < 12; ++e) T[e] += double(w[j]) * An[j * 12 + e];
    }
    float* out = &o.vertices[size_t(nv) * 3];
    for (int r = 0; r < 3; ++r)
      out[r] = static_cast<float>(T[r * 4] * vp[0] + T[r * 4 + 1] * vp[1] + T[r * 4 + 2] * vp[2] + T[r * 4 + 3]);
    if (intermediates)
      for (int c = 0; c < 3; ++c) {
        o.v_shaped[size_t(nv) * 3 + c] = static_cast<float>(vs[c]);
        o.v_posed[size_t(nv) * 3 + c] = static_cast<float>(vp[c]);
      }
  }

  // Output joints: the posed joints, then the fingertip vertices, in the model's joint order.
  for (int n = 0; n < N; ++n)
    for (int k = 0; k < K; ++k) {
      const int src = m_.joint_map[k];
      const float* s = src < J ? &o.joints16[(size_t(n) * J + src) * 3]
                               : &o.vertices[(size_t(n) * V + m_.fingertips[src - J]) * 3];
      for (int c = 0; c < 3; ++c) o.joints[(size_t(n) * K + k) * 3 + c] = s[c];
    }
  if (intermediates) o.pose_feature = std::move(pf);
  return o;
}

}  // namespace haptic::ref
