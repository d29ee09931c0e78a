#include "host/demo_camera.h"

#include <Eigen/Geometry>

#include <cmath>
#include <cstdint>

namespace haptic {

namespace {

constexpr double kPi = 3.14159265358979323846;

// A grey level in [0, 1) for an integer cell (a 2D integer hash: deterministic, no state).
double cell_value(int64_t i, int64_t j, uint64_t salt) {
  uint64_t h = uint64_t(i) * 0x9E3779B97F4A7C15ull ^ (uint64_t(j) + salt) * 0xC2B2AE3D27D4EB4Full;
  h ^= h >> 31;
  h *= 0xBF58476D1CE4E5B9ull;
  h ^= h >> 29;
  return double(h >> 11) * (1.0 / 9007199254740992.0);
}

// The wall's texture at world point (X, Y): 0.35 m cells of contrasting greys (at 8 m, about
// 18 px at the demo's focal length) with 0.12 m cells of lower contrast on top, slightly tinted.
cv::Vec3d wall_texture(double X, double Y) {
  const double big = cell_value(int64_t(std::floor(X / 0.35)), int64_t(std::floor(Y / 0.35)), 1);
  const double small = cell_value(int64_t(std::floor(X / 0.12)), int64_t(std::floor(Y / 0.12)), 2);
  const double g = 40 + 150 * big + 50 * small;
  return cv::Vec3d(g * 0.95, g, g * 1.05 > 255 ? 255 : g * 1.05);
}

}  // namespace

Eigen::Matrix4d demo_camera_pose(const DemoCameraPath& path, int t, int frames) {
  const double u = double(t) / double(std::max(frames - 1, 1));
  const double yaw = path.yaw_deg * kPi / 180 * std::sin(2 * kPi * u);
  const double pitch = path.pitch_deg * kPi / 180 * std::sin(kPi * u);
  const Eigen::Matrix3d R = (Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitX()) *
                             Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitY())).toRotationMatrix();
  const Eigen::Vector3d centre = path.shift * (0.5 - 0.5 * std::cos(kPi * u));
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  T.topLeftCorner<3, 3>() = R;
  T.topRightCorner<3, 1>() = -R * centre;
  return T;
}

cv::Mat render_demo_wall(const DemoCameraPath& path, const Eigen::Matrix4d& cam_T_world, const Projection& proj,
                         int w, int h) {
  const Eigen::Matrix3d Rt = cam_T_world.topLeftCorner<3, 3>().transpose();
  const Eigen::Vector3d centre = -Rt * cam_T_world.topRightCorner<3, 1>();
  cv::Mat bgr(h, w, CV_8UC3);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      cv::Vec3d sum(0, 0, 0);
      for (int s = 0; s < 4; ++s) {
        // Samples at +-1/4 px around the pixel centre (integer coordinates, as the rasteriser).
        const double u = x - 0.25 + 0.5 * (s % 2), v = y - 0.25 + 0.5 * (s / 2);
        const Eigen::Vector3d ray = Rt * Eigen::Vector3d((u - proj.cx) / proj.f, (v - proj.cy) / proj.f, 1.0);
        // The sweep never turns the view past the wall's plane (ray.z > 0 for any pixel).
        const double k = (path.wall_distance - centre.z()) / ray.z();
        sum += wall_texture(centre.x() + k * ray.x(), centre.y() + k * ray.y());
      }
      for (int c = 0; c < 3; ++c) bgr.at<cv::Vec3b>(y, x)[c] = cv::saturate_cast<uchar>(sum[c] / 4);
    }
  return bgr;
}

}  // namespace haptic
