#include "host/camera/rotation_ransac.h"

#include <Eigen/Geometry>
#include <Eigen/LU>
#include <Eigen/SVD>

#include <algorithm>
#include <cmath>
#include <random>

namespace haptic {

Eigen::Matrix3d kabsch_rotation(const std::vector<Eigen::Vector3d>& b1, const std::vector<Eigen::Vector3d>& b2,
                                const std::vector<int>& ids) {
  Eigen::Matrix3d H = Eigen::Matrix3d::Zero();
  for (int i : ids) H += b1[size_t(i)] * b2[size_t(i)].transpose();
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(H, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::Matrix3d& U = svd.matrixU();
  const Eigen::Matrix3d& V = svd.matrixV();
  // The sign fix keeps a proper rotation when the best orthogonal fit is a reflection.
  Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
  D(2, 2) = (V * U.transpose()).determinant() < 0 ? -1.0 : 1.0;
  return V * D * U.transpose();
}

double bearing_angle(const Eigen::Matrix3d& R, const Eigen::Vector3d& b1, const Eigen::Vector3d& b2) {
  const Eigen::Vector3d p = R * b1;
  return std::atan2(p.cross(b2).norm(), p.dot(b2));
}

namespace {

int count_inliers(const Eigen::Matrix3d& R, const std::vector<Eigen::Vector3d>& b1,
                  const std::vector<Eigen::Vector3d>& b2, double max_angle, std::vector<unsigned char>* mask) {
  int n = 0;
  if (mask) mask->assign(b1.size(), 0);
  for (size_t i = 0; i < b1.size(); ++i)
    if (bearing_angle(R, b1[i], b2[i]) <= max_angle) {
      ++n;
      if (mask) (*mask)[i] = 1;
    }
  return n;
}

}  // namespace

RotationFit ransac_rotation(const std::vector<Eigen::Vector3d>& b1, const std::vector<Eigen::Vector3d>& b2,
                            double max_angle, int iterations, uint64_t seed) {
  RotationFit fit;
  const int n = int(b1.size());
  fit.inlier.assign(size_t(n), 0);
  if (n < 2) return fit;
  std::mt19937_64 rng(seed);
  std::uniform_int_distribution<int> pick(0, n - 1);
  // Two rays closer than this (radians) fix the rotation about their common axis poorly.
  constexpr double kMinSpread = 0.02;
  int best = -1;
  Eigen::Matrix3d bestR = Eigen::Matrix3d::Identity();
  int needed = iterations;
  for (int it = 0; it < needed; ++it) {
    const int i = pick(rng), j = pick(rng);
    if (i == j || std::acos(std::clamp(b1[size_t(i)].dot(b1[size_t(j)]), -1.0, 1.0)) < kMinSpread) continue;
    const Eigen::Matrix3d R = kabsch_rotation(b1, b2, {i, j});
    const int c = count_inliers(R, b1, b2, max_angle, nullptr);
    if (c > best) {
      best = c;
      bestR = R;
      // Samples needed for a 99.9% chance of one all-inlier pair at the ratio seen so far.
      const double w = double(c) / n;
      const double p_good = w * w;
      if (p_good > 1 - 1e-12) needed = std::min(needed, it + 1);
      else if (p_good > 0) needed = std::min(iterations, int(std::ceil(std::log(1e-3) / std::log(1 - p_good))));
    }
  }
  if (best < 2) return fit;
  // Refit on the inliers and re-label, twice: the refit moves the threshold's boundary a little.
  Eigen::Matrix3d R = bestR;
  for (int round = 0; round < 2; ++round) {
    std::vector<unsigned char> mask;
    if (count_inliers(R, b1, b2, max_angle, &mask) < 2) break;
    std::vector<int> ids;
    for (int i = 0; i < n; ++i)
      if (mask[size_t(i)]) ids.push_back(i);
    R = kabsch_rotation(b1, b2, ids);
  }
  fit.R = R;
  fit.inliers = count_inliers(R, b1, b2, max_angle, &fit.inlier);
  return fit;
}

}  // namespace haptic
