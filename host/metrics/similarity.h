#pragma once
// The similarity transform (isotropic scale, rotation, translation) that best maps one point set
// onto another in the least-squares sense, by Umeyama's closed form (IEEE PAMI 13(4), 1991).
// The trajectory metrics align a prediction to the ground truth with it.
#include <Eigen/Core>

namespace haptic::metrics {

struct Similarity {
  double scale = 1.0;
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();

  // scale * rotation * p + translation, column by column.
  Eigen::Matrix3Xd apply(const Eigen::Matrix3Xd& points) const;
};

// Minimises sum_i w_i * |scale * R * src_i + t - dst_i|^2 over scale >= 0 and R a proper rotation
// (det +1: Umeyama's sign correction keeps a reflection out even where it would fit better).
// `weights` (one per column, >= 0) may be empty for all ones; a zero weight leaves a point out,
// which is how invalid frames are masked. Throws std::invalid_argument when the sizes disagree
// or no point has positive weight. When the weighted source points all coincide (zero
// variance) no scale or rotation is determined: the result is the translation of the weighted
// means with scale 1 and no rotation.
Similarity fit_similarity(const Eigen::Matrix3Xd& src, const Eigen::Matrix3Xd& dst,
                          const Eigen::VectorXd& weights = Eigen::VectorXd());

}  // namespace haptic::metrics
