#include "host/metrics/similarity.h"

#include <Eigen/LU>
#include <Eigen/SVD>

#include <stdexcept>

namespace haptic::metrics {

Eigen::Matrix3Xd Similarity::apply(const Eigen::Matrix3Xd& points) const {
  return ((scale * rotation) * points).colwise() + translation;
}

Similarity fit_similarity(const Eigen::Matrix3Xd& src, const Eigen::Matrix3Xd& dst,
                          const Eigen::VectorXd& weights) {
  const Eigen::Index n = src.cols();
  if (dst.cols() != n) throw std::invalid_argument("fit_similarity: source and target differ in size");
  Eigen::VectorXd w = weights.size() == 0 ? Eigen::VectorXd::Ones(n) : weights;
  if (w.size() != n) throw std::invalid_argument("fit_similarity: one weight per point expected");
  if ((w.array() < 0).any()) throw std::invalid_argument("fit_similarity: negative weight");
  const double total = w.sum();
  if (!(total > 0)) throw std::invalid_argument("fit_similarity: no point with positive weight");
  w /= total;

  const Eigen::Vector3d mu_src = src * w;
  const Eigen::Vector3d mu_dst = dst * w;
  const Eigen::Matrix3Xd xs = src.colwise() - mu_src;
  const Eigen::Matrix3Xd xd = dst.colwise() - mu_dst;
  const double var_src = (xs.colwise().squaredNorm() * w)(0);

  Similarity out;
  if (!(var_src > 0)) {
    out.translation = mu_dst - mu_src;
    return out;
  }
  // Weighted cross-covariance of target and source (Umeyama's Sigma_xy).
  const Eigen::Matrix3d cov = xd * w.asDiagonal() * xs.transpose();
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(cov, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Vector3d d = Eigen::Vector3d::Ones();
  // det(U) det(V) < 0 means the best orthogonal fit is a reflection; flipping the axis of the
  // smallest singular value gives the best proper rotation (also right for rank-2 covariance).
  if (svd.matrixU().determinant() * svd.matrixV().determinant() < 0) d(2) = -1;
  out.rotation = svd.matrixU() * d.asDiagonal() * svd.matrixV().transpose();
  out.scale = svd.singularValues().dot(d) / var_src;
  out.translation = mu_dst - out.scale * out.rotation * mu_src;
  return out;
}

}  // namespace haptic::metrics
