#include "host/camera/rotation_estimate.h"

#include "host/camera/background_tracks.h"
#include "host/camera/rotation_ransac.h"
#include "host/camera/rotation_window.h"
#include "host/video_source.h"
#include "model/io/array.h"

#include <opencv2/imgproc.hpp>

#include <cmath>
#include <cstdio>

namespace haptic {

namespace {

Eigen::Vector3d bearing(const cv::Point2f& p, const Intrinsics& k) {
  return Eigen::Vector3d((p.x - k.cx) / k.fx, (p.y - k.cy) / k.fy, 1.0).normalized();
}

}  // namespace

RotationEstimate estimate_camera_rotation_report(const std::string& video_path, const Intrinsics& intr,
                                                 const std::vector<std::vector<Box>>& hand_boxes,
                                                 const RotationEstimateOptions& opts) {
  if (!(intr.fx > 0) || !(intr.fy > 0) || !std::isfinite(intr.cx) || !std::isfinite(intr.cy))
    throw InputError(video_path + ": camera rotation estimate: the intrinsics need fx, fy > 0 and finite cx, cy (got fx " +
                     std::to_string(intr.fx) + ", fy " + std::to_string(intr.fy) + ")");
  if (opts.window < 1 || opts.min_inliers < 3 || !(opts.inlier_px > 0) || opts.max_corners < opts.min_inliers)
    throw InputError("camera rotation estimate: options need window >= 1, min_inliers >= 3, inlier_px > 0 and "
                     "max_corners >= min_inliers");
  VideoSource src(video_path);
  const int64_t N = src.frames();
  if (!hand_boxes.empty() && int64_t(hand_boxes.size()) != N)
    throw InputError(video_path + ": camera rotation estimate: hand boxes given for " +
                     std::to_string(hand_boxes.size()) + " frames, the video has " + std::to_string(N) +
                     " (one list per frame, or none)");

  BackgroundTrackOptions to;
  to.box_margin = opts.box_margin;
  to.max_corners = opts.max_corners;
  BackgroundTracker tracker(to);
  const double focal = 0.5 * (double(intr.fx) + double(intr.fy));
  const double max_angle = opts.inlier_px / focal;
  WindowRefineOptions wo;
  wo.focal_px = focal;
  wo.huber_px = opts.huber_px;

  RotationEstimate r;
  CameraTrajectory& traj = r.trajectory;
  traj.source = "estimated";
  traj.file = video_path;
  traj.translation_known = false;
  std::vector<Eigen::Matrix3d> R(size_t(N), Eigen::Matrix3d::Identity());
  std::vector<std::vector<BearingObs>> obs{size_t(N)};
  // Frozen in the window refinement: frame 0 (the world) and the filled frames, whose rotation
  // is an assumption, not a measurement.
  std::vector<unsigned char> frozen(size_t(N), 0);
  traj.support.assign(size_t(N), -1);
  traj.filled.assign(size_t(N), 0);
  r.tracked.assign(size_t(N), 0);
  int ref_frame = 0;
  const std::vector<Box> none;
  auto warn = [&](std::string msg) {
    if (!opts.quiet) std::fprintf(stderr, "haptic: warning: %s\n", msg.c_str());
    r.warnings.push_back(std::move(msg));
  };
  auto observe = [&](int64_t i, const BackgroundMatches& m, const std::vector<unsigned char>* keep) {
    for (size_t k = 0; k < m.ids.size(); ++k)
      if (!keep || (*keep)[k]) obs[size_t(i)].push_back({m.ids[k], bearing(m.cur[k], intr)});
  };

  cv::Mat rgb, gray;
  for (int64_t i = 0; i < N; ++i) {
    if (!src.next(rgb)) throw InputError(video_path + ": ended at frame " + std::to_string(i) + " of " + std::to_string(N));
    cv::cvtColor(rgb, gray, cv::COLOR_RGB2GRAY);
    const cv::Mat mask = tracker.background_mask(gray.size(), hand_boxes.empty() ? none : hand_boxes[size_t(i)]);
    if (i == 0) {
      frozen[0] = 1;
      observe(0, tracker.set_reference(gray, mask, {}, {}), nullptr);
      continue;
    }
    const BackgroundMatches m = tracker.track(gray, mask);
    r.tracked[size_t(i)] = int(m.ids.size());
    std::vector<Eigen::Vector3d> b1, b2;
    for (size_t k = 0; k < m.ids.size(); ++k) {
      b1.push_back(bearing(m.ref[k], intr));
      b2.push_back(bearing(m.cur[k], intr));
    }
    const RotationFit fit = ransac_rotation(b1, b2, max_angle, 300, uint64_t(i) + 1);
    traj.support[size_t(i)] = fit.inliers;
    if (fit.inliers >= opts.min_inliers) {
      R[size_t(i)] = fit.R * R[size_t(ref_frame)];
      std::vector<int> ids;
      std::vector<cv::Point2f> pts;
      for (size_t k = 0; k < m.ids.size(); ++k)
        if (fit.inlier[k]) ids.push_back(m.ids[k]), pts.push_back(m.cur[k]);
      observe(i, m, &fit.inlier);
      observe(i, tracker.set_reference(gray, mask, ids, pts), nullptr);
      ref_frame = int(i);
      if (opts.window > 1)
        refine_rotation_window(R, obs, frozen, int(std::max<int64_t>(0, i - opts.window + 1)), int(i), wo);
      continue;
    }
    // Failed: the previous rotation is repeated. The reference stays the last good frame, so
    // the next frame can still be measured against it (a blank or blurred frame in between),
    // unless this frame has background of its own to start again from (a cut, a jump LK
    // cannot follow): then it becomes the reference, with the repeated rotation.
    R[size_t(i)] = R[size_t(i - 1)];
    traj.filled[size_t(i)] = 1;
    frozen[size_t(i)] = 1;
    std::string msg = "camera rotation estimate: frame " + std::to_string(i) + " has " +
                      std::to_string(fit.inliers) + " background inliers (" + std::to_string(m.ids.size()) +
                      " tracked, at least " + std::to_string(opts.min_inliers) +
                      " needed); it repeats the previous frame's rotation";
    if (int(tracker.corners(gray, mask).size()) >= 2 * opts.min_inliers) {
      observe(i, tracker.set_reference(gray, mask, {}, {}), nullptr);
      ref_frame = int(i);
      msg += ", and the frames after it are measured from it";
    }
    warn(std::move(msg));
  }
  // A filled frame that measured nothing repeats its predecessor's final rotation (the window
  // refinement may have moved that one after the fill). One that became a reference keeps the
  // value the later frames were chained from.
  for (int64_t i = 1; i < N; ++i)
    if (traj.filled[size_t(i)] && obs[size_t(i)].empty()) R[size_t(i)] = R[size_t(i - 1)];
  traj.cam_T_world.assign(size_t(N), Eigen::Matrix4d::Identity());
  for (int64_t i = 0; i < N; ++i) traj.cam_T_world[size_t(i)].topLeftCorner<3, 3>() = R[size_t(i)];
  return r;
}

CameraTrajectory estimate_camera_rotation(const std::string& video_path, const Intrinsics& intr,
                                          const std::vector<std::vector<Box>>& hand_boxes,
                                          const RotationEstimateOptions& opts) {
  return estimate_camera_rotation_report(video_path, intr, hand_boxes, opts).trajectory;
}

}  // namespace haptic
