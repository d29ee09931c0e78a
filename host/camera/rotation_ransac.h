#pragma once
// The rotation-only model between two views of a static background seen from one centre:
// b2 = R b1 for matched unit bearings (normalised camera rays). Fitted by RANSAC over minimal
// two-bearing samples (Kabsch on two non-parallel rays fixes R), then refitted on the inliers.
#include <Eigen/Core>

#include <cstdint>
#include <vector>

namespace haptic {

// The rotation R minimising sum |b2 - R b1|^2 over the listed pairs (Kabsch / orthogonal
// Procrustes, det R = +1). Any subset of at least two non-parallel pairs.
Eigen::Matrix3d kabsch_rotation(const std::vector<Eigen::Vector3d>& b1, const std::vector<Eigen::Vector3d>& b2,
                                const std::vector<int>& ids);

// The angle (radians) between b2 and R b1.
double bearing_angle(const Eigen::Matrix3d& R, const Eigen::Vector3d& b1, const Eigen::Vector3d& b2);

struct RotationFit {
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  std::vector<unsigned char> inlier;  // per pair
  int inliers = 0;
};

// max_angle: a pair whose angular error exceeds it is an outlier. iterations: the most samples
// drawn (fewer when the inlier ratio found so far makes a better sample unlikely, 99.9%).
// Deterministic for a given seed. Fewer than two pairs: no inliers, R = identity.
RotationFit ransac_rotation(const std::vector<Eigen::Vector3d>& b1, const std::vector<Eigen::Vector3d>& b2,
                            double max_angle, int iterations = 300, uint64_t seed = 1);

}  // namespace haptic
