// The camera rotation estimate (issue 18) against the moving-camera demo scene, whose true
// poses are known: rotation error, the static camera, hands that fill much of the frame, and a
// featureless frame in the middle.
#include "host/camera/background_tracks.h"
#include "host/camera/rotation_estimate.h"
#include "host/camera/rotation_ransac.h"
#include "host/camera/rotation_window.h"
#include "host/demo_scene.h"
#include "host/outputs/video_file.h"
#include "host/video_source.h"
#include "testutil.h"

#include <Eigen/Geometry>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <random>

namespace haptic {
namespace {

constexpr double kDeg = 180.0 / 3.14159265358979323846;

// Geodesic angle (degrees) of R_a R_b^T (through the quaternion: acos of the trace loses
// precision near zero).
double angle_deg(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  return Eigen::AngleAxisd(Eigen::Matrix3d(a * b.transpose())).angle() * kDeg;
}

struct Errors {
  double mean = 0, max = 0;
};

Errors rotation_errors(const CameraTrajectory& est, const std::vector<Eigen::Matrix4d>& truth) {
  Errors e;
  for (size_t i = 0; i < truth.size(); ++i) {
    const double a = angle_deg(est.cam_T_world[i].topLeftCorner<3, 3>(), truth[i].topLeftCorner<3, 3>());
    e.mean += a / double(truth.size());
    e.max = std::max(e.max, a);
  }
  return e;
}

double largest_true_rotation(const std::vector<Eigen::Matrix4d>& truth) {
  double m = 0;
  for (const auto& T : truth) m = std::max(m, angle_deg(T.topLeftCorner<3, 3>(), Eigen::Matrix3d::Identity()));
  return m;
}

// The goal at 320x240 over 60 frames. The demo's translation alone accounts for up to
// |shift_xy| / wall_distance = 0.028 / 8 rad = 0.2 degrees (parallax the rotation-only model
// reads as rotation), leaving the rest for tracking noise and drift.
constexpr double kMeanDeg = 0.5, kMaxDeg = 1.5;

RotationEstimate run_estimate(const DemoScene& s, const std::vector<std::vector<Box>>& boxes,
                              const RotationEstimateOptions& o = {}) {
  const auto t0 = std::chrono::steady_clock::now();
  const std::clock_t c0 = std::clock();
  RotationEstimate r = estimate_camera_rotation_report(s.video, s.intrinsics, boxes, o);
  std::printf("estimate: %d frames in %.2f s (%.2f s of CPU)\n", s.frames,
              std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(),
              double(std::clock() - c0) / CLOCKS_PER_SEC);
  return r;
}

TEST(CameraRotation, RansacRecoversRotationAmongOutliers) {
  std::mt19937 rng(7);
  std::normal_distribution<double> n(0, 1);
  const Eigen::Matrix3d R = Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  std::vector<Eigen::Vector3d> b1, b2;
  for (int i = 0; i < 100; ++i) {
    const Eigen::Vector3d a = Eigen::Vector3d(0.4 * n(rng), 0.3 * n(rng), 1).normalized();
    b1.push_back(a);
    // Every third pair is an outlier: a random other direction.
    b2.push_back(i % 3 == 0 ? Eigen::Vector3d(n(rng), n(rng), 1).normalized() : Eigen::Vector3d(R * a));
  }
  const RotationFit fit = ransac_rotation(b1, b2, 1e-3);
  EXPECT_LT(angle_deg(fit.R, R), 1e-6);
  for (int i = 0; i < 100; ++i) EXPECT_EQ(fit.inlier[size_t(i)], i % 3 == 0 ? 0 : 1) << "pair " << i;
}

TEST(CameraRotation, WindowRefinementPullsPerturbedRotationsBack) {
  // Eight frames seeing the same 150 directions with 0.3 px of noise (f = 400 px); frames 1..7
  // start 0.3 degrees off. The refinement should bring them to the noise's level: pan and tilt
  // to about 0.3 px / 400 / sqrt(150) = 0.004 degrees, the roll (about the optical axis, levered
  // only by the points' ~0.35 spread from the centre) to about 0.01 degrees; the largest of 7
  // frames' errors within 3 sigma, 0.03. Every tenth observation of frame 4 is 20 px off, which
  // the Huber loss must absorb (measured: 0.015 degrees without them, 0.023 with): bound 0.05.
  std::mt19937 rng(11);
  std::normal_distribution<double> n(0, 1);
  constexpr double f = 400, noise_px = 0.3;
  std::vector<Eigen::Vector3d> dirs;
  for (int k = 0; k < 150; ++k) dirs.push_back(Eigen::Vector3d(0.4 * n(rng), 0.3 * n(rng), 1).normalized());
  std::vector<Eigen::Matrix3d> truth, R;
  std::vector<std::vector<BearingObs>> obs(8);
  for (int i = 0; i < 8; ++i) {
    truth.push_back((Eigen::AngleAxisd(0.02 * i, Eigen::Vector3d::UnitY()) *
                     Eigen::AngleAxisd(0.01 * i, Eigen::Vector3d::UnitX())).toRotationMatrix());
    const Eigen::Matrix3d off = Eigen::AngleAxisd(i == 0 ? 0.0 : 0.3 / kDeg, Eigen::Vector3d(n(rng), n(rng), n(rng)).normalized()).toRotationMatrix();
    R.push_back(off * truth.back());
    for (int k = 0; k < 150; ++k) {
      Eigen::Vector3d b = truth.back() * dirs[size_t(k)];
      const double px = (i == 4 && k % 10 == 0) ? 20.0 : noise_px;
      b = (b / b.z() + Eigen::Vector3d(px * n(rng) / f, px * n(rng) / f, 0)).normalized();
      obs[size_t(i)].push_back({k, b});
    }
  }
  double before = 0;
  for (int i = 1; i < 8; ++i) before = std::max(before, angle_deg(R[size_t(i)], truth[size_t(i)]));
  WindowRefineOptions o;
  o.focal_px = f;
  o.huber_px = 1;
  EXPECT_EQ(refine_rotation_window(R, obs, std::vector<unsigned char>(8, 0), 0, 7, o), 8 * 150);
  EXPECT_LT(angle_deg(R[0], truth[0]), 1e-12);  // the window's first frame is held
  double after = 0;
  for (int i = 1; i < 8; ++i) after = std::max(after, angle_deg(R[size_t(i)], truth[size_t(i)]));
  std::printf("window refinement: largest error %.4f deg before, %.4f deg after\n", before, after);
  EXPECT_LT(after, 0.05);
}

TEST(CameraRotation, MovingCameraMatchesTruth) {
  test::TempDir dir;
  const DemoCameraPath path;
  const auto t0 = std::chrono::steady_clock::now();
  const DemoScene s = make_demo_scene(dir / "scene", 1, 60, &path);
  std::printf("render: 60 frames in %.2f s\n",
              std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  // The truth must move enough that an estimate stuck at the identity fails.
  ASSERT_GT(largest_true_rotation(s.cam_T_world), 5 * kMaxDeg);
  const RotationEstimate r = run_estimate(s, s.hand_boxes);
  const CameraTrajectory& t = r.trajectory;
  ASSERT_EQ(t.cam_T_world.size(), 60u);
  EXPECT_EQ(t.source, "estimated");
  EXPECT_FALSE(t.translation_known);
  EXPECT_TRUE(r.warnings.empty()) << r.warnings.front();
  EXPECT_EQ(t.support[0], -1);
  for (int i = 0; i < 60; ++i) {
    EXPECT_EQ(t.filled[size_t(i)], 0) << "frame " << i;
    EXPECT_TRUE((t.cam_T_world[size_t(i)].topRightCorner<3, 1>().isZero())) << "frame " << i;
    if (i > 0) EXPECT_GE(t.support[size_t(i)], 50) << "frame " << i;
  }
  const Errors e = rotation_errors(t, s.cam_T_world);
  std::printf("moving camera: rotation error mean %.3f deg, max %.3f deg (true rotation up to %.1f deg)\n", e.mean,
              e.max, largest_true_rotation(s.cam_T_world));
  EXPECT_LE(e.mean, kMeanDeg);
  EXPECT_LE(e.max, kMaxDeg);
}

TEST(CameraRotation, PureRotationIsNearlyExact) {
  // Without the translation there is no parallax, so what is left is the estimator's own error
  // (tracking noise on compressed frames, drift of the chain): measured 0.007 degrees mean, 0.016
  // max over these 24 frames (0.11 px at f = 400 px). 0.05 degrees leaves room for other codecs
  // and OpenCV builds while catching a regression that the parallax bias above would hide.
  test::TempDir dir;
  DemoCameraPath pure;
  pure.shift.setZero();
  const DemoScene s = make_demo_scene(dir / "scene", 6, 24, &pure);
  ASSERT_GT(largest_true_rotation(s.cam_T_world), 5.0);
  const Errors e = rotation_errors(run_estimate(s, s.hand_boxes).trajectory, s.cam_T_world);
  std::printf("pure rotation: rotation error mean %.4f deg, max %.4f deg\n", e.mean, e.max);
  EXPECT_LE(e.max, 0.05);
}

TEST(CameraRotation, StaticCameraGivesIdentity) {
  test::TempDir dir;
  DemoCameraPath still;
  still.yaw_deg = still.pitch_deg = 0;
  still.shift.setZero();
  const DemoScene s = make_demo_scene(dir / "scene", 2, 12, &still);
  const RotationEstimate r = run_estimate(s, s.hand_boxes);
  const Errors e = rotation_errors(r.trajectory, s.cam_T_world);
  std::printf("static camera: mean %.4f deg, max %.4f deg\n", e.mean, e.max);
  // Nothing moves behind the hands: only compression noise, far below a tenth of a degree
  // (0.1 deg is 0.7 px at f = 400 px).
  EXPECT_LE(e.max, 0.1);
  for (unsigned char f : r.trajectory.filled) EXPECT_EQ(f, 0);
}

TEST(CameraRotation, HandsCoveringMuchOfTheFrameAreMasked) {
  test::TempDir dir;
  DemoCameraPath near;
  // Hands at ~0.4 m instead of ~0.9 (an egocentric close-up): with the boxes' margins, most of
  // the frame is masked.
  near.hand_distance = 0.45;
  const DemoScene s = make_demo_scene(dir / "scene", 3, 30, &near);
  // The masked share of the frame (boxes grown by the default margin), so the test knows it
  // tests what it says.
  double covered = 0;
  const RotationEstimateOptions o;
  for (const auto& boxes : s.hand_boxes) {
    cv::Mat m(240, 320, CV_8U, cv::Scalar(0));
    for (const Box& b : boxes) {
      const float mx = o.box_margin * (b.x2 - b.x1), my = o.box_margin * (b.y2 - b.y1);
      cv::rectangle(m, cv::Point(int(b.x1 - mx), int(b.y1 - my)), cv::Point(int(b.x2 + mx), int(b.y2 + my)),
                    cv::Scalar(255), -1);
    }
    covered += double(cv::countNonZero(m)) / (320.0 * 240.0) / double(s.hand_boxes.size());
  }
  std::printf("hands mask %.0f%% of the frame on average\n", 100 * covered);
  ASSERT_GT(covered, 0.6);
  const RotationEstimate r = run_estimate(s, s.hand_boxes);
  EXPECT_TRUE(r.warnings.empty()) << r.warnings.front();
  const Errors e = rotation_errors(r.trajectory, s.cam_T_world);
  std::printf("large hands: rotation error mean %.3f deg, max %.3f deg\n", e.mean, e.max);
  EXPECT_LE(e.mean, kMeanDeg);
  EXPECT_LE(e.max, kMaxDeg);
  // The hands' own pixels are not what RANSAC would reject here (the shaded hands have few
  // corners, the estimate copes without the masks too), so the masks are checked directly: no
  // background point is ever taken from or followed into a grown box.
  BackgroundTrackOptions to;
  to.box_margin = o.box_margin;
  BackgroundTracker tracker(to);
  VideoSource src(s.video);
  cv::Mat rgb, gray, prev_mask;
  int followed = 0;
  for (int i = 0; src.next(rgb); ++i) {
    cv::cvtColor(rgb, gray, cv::COLOR_RGB2GRAY);
    const cv::Mat mask = tracker.background_mask(gray.size(), s.hand_boxes[size_t(i)]);
    auto inside = [](const cv::Mat& m, const cv::Point2f& p) {
      return m.at<unsigned char>(int(std::lround(p.y)), int(std::lround(p.x))) == 0;
    };
    BackgroundMatches m;
    if (i > 0) {
      m = tracker.track(gray, mask);
      followed += int(m.ids.size());
      for (size_t k = 0; k < m.ids.size(); ++k) {
        EXPECT_FALSE(inside(mask, m.cur[k])) << "frame " << i << " point " << m.cur[k];
        EXPECT_FALSE(inside(prev_mask, m.ref[k])) << "frame " << i - 1 << " point " << m.ref[k];
      }
    }
    for (const cv::Point2f& p : tracker.set_reference(gray, mask, m.ids, m.cur).cur)
      EXPECT_FALSE(inside(mask, p)) << "frame " << i << " new corner " << p;
    prev_mask = mask;
  }
  EXPECT_GT(followed, 29 * 50);  // and the masks leave enough to follow
}

TEST(CameraRotation, FeaturelessFrameIsFilledAndReported) {
  test::TempDir dir;
  const DemoCameraPath path;
  const DemoScene s = make_demo_scene(dir / "scene", 4, 24, &path);
  // The same video with frame 12 a flat grey (a dropped or overexposed frame). It falls where
  // the camera turns fastest, 2.7 degrees a frame: frame 13 is measured from frame 11, 5.4
  // degrees (38 px) away, within the pyramid's reach.
  const std::string blanked = dir / "blank.mp4";
  {
    VideoSource src(s.video);
    Mp4Writer out(blanked, cv::Size(src.width(), src.height()), 12.0);
    cv::Mat rgb, bgr;
    for (int i = 0; src.next(rgb); ++i) {
      cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
      if (i == 12) bgr.setTo(cv::Scalar(128, 128, 128));
      out.write(bgr);
    }
    out.finish();
  }
  const RotationEstimate r = estimate_camera_rotation_report(blanked, s.intrinsics, s.hand_boxes);
  const CameraTrajectory& t = r.trajectory;
  ASSERT_EQ(t.filled.size(), 24u);
  for (int i = 0; i < 24; ++i) EXPECT_EQ(t.filled[size_t(i)], i == 12 ? 1 : 0) << "frame " << i;
  ASSERT_EQ(r.warnings.size(), 1u);
  EXPECT_NE(r.warnings[0].find("frame 12 "), std::string::npos) << r.warnings[0];
  EXPECT_LT(t.support[12], RotationEstimateOptions{}.min_inliers);
  EXPECT_TRUE(t.cam_T_world[12].isApprox(t.cam_T_world[11]));
  // The frames after it are measured against frame 11, so the chain is not broken.
  const Errors e = rotation_errors(t, s.cam_T_world);
  double after = 0;
  for (int i = 13; i < 24; ++i)
    after = std::max(after, angle_deg(t.cam_T_world[size_t(i)].topLeftCorner<3, 3>(),
                                      s.cam_T_world[size_t(i)].topLeftCorner<3, 3>()));
  std::printf("featureless frame: max error after it %.3f deg (all frames: max %.3f)\n", after, e.max);
  EXPECT_LE(after, kMaxDeg);
}

TEST(CameraRotation, BoxesForTheWrongNumberOfFramesAreAnError) {
  test::TempDir dir;
  const DemoCameraPath path;
  const DemoScene s = make_demo_scene(dir / "scene", 5, 4, &path);
  const std::string msg = test::error_of(
      [&] { estimate_camera_rotation(s.video, s.intrinsics, std::vector<std::vector<Box>>(3)); });
  EXPECT_NE(msg.find(s.video), std::string::npos) << msg;
  EXPECT_NE(msg.find("3 frames"), std::string::npos) << msg;
  EXPECT_NE(msg.find("has 4"), std::string::npos) << msg;
}

}  // namespace
}  // namespace haptic
