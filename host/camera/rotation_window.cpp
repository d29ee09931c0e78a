#include "host/camera/rotation_window.h"

#include <ceres/ceres.h>
#include <ceres/rotation.h>
#include <ceres/sphere_manifold.h>
#include <Eigen/Geometry>

#include <array>
#include <map>
#include <memory>

namespace haptic {

namespace {

// Frame rotation R = exp(w) R0 with w the free 3-vector (zero at the start), so the
// parameterisation is regular around the initial estimate; d is a unit vector (sphere).
struct BearingResidual {
  Eigen::Matrix3d R0;
  Eigen::Vector3d b;
  double scale;

  template <typename T>
  bool operator()(const T* w, const T* d, T* r) const {
    T q[3];
    for (int i = 0; i < 3; ++i) q[i] = R0(i, 0) * d[0] + R0(i, 1) * d[1] + R0(i, 2) * d[2];
    T p[3];
    ceres::AngleAxisRotatePoint(w, q, p);
    using std::sqrt;
    const T n = sqrt(p[0] * p[0] + p[1] * p[1] + p[2] * p[2]);
    for (int i = 0; i < 3; ++i) r[i] = scale * (p[i] / n - b[i]);
    return true;
  }
};

}  // namespace

int refine_rotation_window(std::vector<Eigen::Matrix3d>& cam_R_world, const std::vector<std::vector<BearingObs>>& obs,
                           const std::vector<unsigned char>& frozen, int first, int last,
                           const WindowRefineOptions& o) {
  // The window's first frame is its gauge: held fixed like the frozen ones.
  auto fixed = [&](int i) { return i == first || frozen[size_t(i)] != 0; };
  // Tracks seen in at least two frames of the window, and at least one of them free.
  std::map<int, int> seen, seen_free;
  for (int i = first; i <= last; ++i)
    for (const BearingObs& ob : obs[size_t(i)]) {
      ++seen[ob.track];
      if (!fixed(i)) ++seen_free[ob.track];
    }

  ceres::SphereManifold<3> sphere;
  ceres::Problem::Options po;
  po.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  ceres::Problem problem(po);
  std::vector<std::array<double, 3>> w(size_t(last - first + 1), {0, 0, 0});
  std::map<int, Eigen::Vector3d> dir;
  int used = 0;
  for (int i = first; i <= last; ++i) {
    const Eigen::Matrix3d& R0 = cam_R_world[size_t(i)];
    for (const BearingObs& ob : obs[size_t(i)]) {
      if (seen[ob.track] < 2 || seen_free[ob.track] < 1) continue;
      // The direction starts where its first observation in the window puts it.
      auto [it, fresh] = dir.try_emplace(ob.track, R0.transpose() * ob.b);
      double* d = it->second.data();
      if (fresh) {
        problem.AddParameterBlock(d, 3);
        problem.SetManifold(d, &sphere);
      }
      auto* cost = new ceres::AutoDiffCostFunction<BearingResidual, 3, 3, 3>(
          new BearingResidual{R0, ob.b, o.focal_px});
      problem.AddResidualBlock(cost, new ceres::HuberLoss(o.huber_px), w[size_t(i - first)].data(), d);
      ++used;
    }
    if (fixed(i) && problem.HasParameterBlock(w[size_t(i - first)].data()))
      problem.SetParameterBlockConstant(w[size_t(i - first)].data());
  }
  if (used == 0) return 0;
  ceres::Solver::Options so;
  // Few frames and many directions: eliminating the directions (Schur) leaves a small dense
  // system in the frames' rotations.
  so.linear_solver_type = ceres::DENSE_SCHUR;
  so.max_num_iterations = o.max_iterations;
  so.num_threads = 1;
  so.logging_type = ceres::SILENT;
  ceres::Solver::Summary summary;
  ceres::Solve(so, &problem, &summary);
  for (int i = first; i <= last; ++i) {
    if (fixed(i)) continue;
    const Eigen::Vector3d v(w[size_t(i - first)][0], w[size_t(i - first)][1], w[size_t(i - first)][2]);
    const double a = v.norm();
    if (a > 0) cam_R_world[size_t(i)] = Eigen::AngleAxisd(a, v / a).toRotationMatrix() * cam_R_world[size_t(i)];
  }
  return used;
}

}  // namespace haptic
