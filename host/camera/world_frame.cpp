#include "host/camera/world_frame.h"

#include "model/io/array.h"

#include <Eigen/LU>

#include <cmath>
#include <stdexcept>

namespace haptic {

CameraTrajectory identity_trajectory(int64_t frames) {
  CameraTrajectory c;
  c.cam_T_world.assign(size_t(frames), Eigen::Matrix4d::Identity());
  c.support.assign(size_t(frames), -1);
  c.filled.assign(size_t(frames), 0);
  c.translation_known = true;
  c.source = "identity";
  return c;
}

void check_camera_trajectory(const CameraTrajectory& c, int64_t frames, const std::string& where) {
  const auto count = [&](size_t got, const char* field) {
    if (int64_t(got) != frames)
      throw InputError(where + ": camera trajectory field '" + field + "' has " + std::to_string(got) +
                       " entries, expected one per frame (" + std::to_string(frames) + ")");
  };
  count(c.cam_T_world.size(), "cam_T_world");
  count(c.support.size(), "support");
  count(c.filled.size(), "filled");
  for (int64_t f = 0; f < frames; ++f) {
    const Eigen::Matrix4d& m = c.cam_T_world[size_t(f)];
    const Eigen::Matrix3d R = m.topLeftCorner<3, 3>();
    // 1e-6: the providers project onto SO(3) in double (error ~1e-15); anything near 1e-6
    // is a pose that was never made rigid.
    const bool ok = m.allFinite() && (m.row(3) - Eigen::RowVector4d(0, 0, 0, 1)).cwiseAbs().maxCoeff() == 0 &&
                    (R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() <= 1e-6 &&
                    R.determinant() > 0;
    if (!ok)
      throw InputError(where + ": camera pose of frame " + std::to_string(f) +
                       " is not a finite rigid transform (rotation orthonormal within 1e-6, last row 0 0 0 1)");
  }
}

bool camera_moves(const CameraTrajectory& c) {
  for (const auto& m : c.cam_T_world)
    if ((m - c.cam_T_world.front()).cwiseAbs().maxCoeff() > 1e-12) return true;
  return false;
}

bool track_camera_moves(const TrackResult& t) {
  for (size_t i = 16; i < t.cam_T_world.size(); ++i)
    if (std::abs(t.cam_T_world[i] - t.cam_T_world[i % 16]) > 1e-12) return true;
  return false;
}

Eigen::Matrix4d invert_rigid(const Eigen::Matrix4d& m) {
  const Eigen::Matrix3d R = m.topLeftCorner<3, 3>();
  Eigen::Matrix4d out = Eigen::Matrix4d::Identity();
  out.topLeftCorner<3, 3>() = R.transpose();
  out.topRightCorner<3, 1>() = -R.transpose() * m.topRightCorner<3, 1>();
  return out;
}

std::vector<double> flatten_poses(const CameraTrajectory& c) {
  std::vector<double> out;
  out.reserve(c.cam_T_world.size() * 16);
  for (const auto& m : c.cam_T_world)
    for (int r = 0; r < 4; ++r)
      for (int k = 0; k < 4; ++k) out.push_back(m(r, k));
  return out;
}

Eigen::Matrix4d track_cam_T_world(const TrackResult& t, int f) {
  if (t.cam_T_world.empty()) return Eigen::Matrix4d::Identity();
  if (t.cam_T_world.size() != size_t(t.frames) * 16 || f < 0 || f >= t.frames)
    throw std::invalid_argument("track '" + t.id + "': cam_T_world has " + std::to_string(t.cam_T_world.size()) +
                                " values, expected " + std::to_string(t.frames) + " x 16");
  Eigen::Matrix4d m;
  for (int r = 0; r < 4; ++r)
    for (int k = 0; k < 4; ++k) m(r, k) = t.cam_T_world[size_t(f) * 16 + size_t(r) * 4 + size_t(k)];
  return m;
}

void to_world(const Eigen::Matrix4d& cam_T_world, const float* cam, size_t n, float* out) {
  const Eigen::Matrix3d R = cam_T_world.topLeftCorner<3, 3>();
  const Eigen::Vector3d t = cam_T_world.topRightCorner<3, 1>();
  const Eigen::Matrix3d Rt = R.transpose();
  for (size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d p(cam[i * 3], cam[i * 3 + 1], cam[i * 3 + 2]);
    const Eigen::Vector3d w = Rt * (p - t);
    out[i * 3] = float(w[0]);
    out[i * 3 + 1] = float(w[1]);
    out[i * 3 + 2] = float(w[2]);
  }
}

std::vector<float> world_points(const TrackResult& t, const std::vector<float>& cam, size_t n) {
  if (cam.size() != size_t(t.frames) * n * 3)
    throw std::invalid_argument("track '" + t.id + "': world_points of " + std::to_string(cam.size()) +
                                " values, expected " + std::to_string(t.frames) + " x " + std::to_string(n) + " x 3");
  std::vector<float> out(cam.size());
  for (int f = 0; f < t.frames; ++f)
    to_world(track_cam_T_world(t, f), &cam[size_t(f) * n * 3], n, &out[size_t(f) * n * 3]);
  return out;
}

}  // namespace haptic
