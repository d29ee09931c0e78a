// Windows and write-back (SPEC §3.6), the trajectory math (SPEC §4) on hand-computed cases, and
// the preprocessing invariants (SPEC §3.4-3.5) that need no reference implementation. The
// comparisons with the Python references are in tests/py/test_pipeline_refs.py.
#include "host/preprocess.h"
#include "host/trajectory.h"
#include "host/windows.h"

#include <gtest/gtest.h>

#include <cmath>

using namespace haptic;

TEST(Windows, StrideTMinusOneWithPadding) {
  auto w = make_windows(10, 8);
  ASSERT_EQ(w.size(), 2u);
  EXPECT_EQ(w[0].frames, (std::vector<int64_t>{0, 1, 2, 3, 4, 5, 6, 7}));
  EXPECT_EQ(w[1].frames, (std::vector<int64_t>{7, 8, 9, 9, 9, 9, 9, 9}));
  auto ref = write_back(w, 10);
  EXPECT_EQ(ref[7].window, 0);  // shared frame: the earlier window's result
  EXPECT_EQ(ref[7].slot, 7);
  EXPECT_EQ(ref[8].window, 1);
  EXPECT_EQ(ref[8].slot, 1);
  EXPECT_EQ(ref[9].window, 1);  // padded last frame: the last padded slot
  EXPECT_EQ(ref[9].slot, 7);
}

TEST(Windows, ExactFitsAndShortTracks) {
  EXPECT_EQ(make_windows(8, 8).size(), 1u);
  EXPECT_EQ(make_windows(15, 8).size(), 2u);  // 0..7, 7..14: no padding
  EXPECT_EQ(make_windows(15, 8)[1].frames.back(), 14);
  EXPECT_EQ(make_windows(16, 8).size(), 3u);
  auto one = make_windows(3, 8);
  ASSERT_EQ(one.size(), 1u);
  EXPECT_EQ(one[0].frames, (std::vector<int64_t>{0, 1, 2, 2, 2, 2, 2, 2}));
  EXPECT_EQ(write_back(one, 3)[2].slot, 7);
  auto single = make_windows(4, 1);  // image mode: one frame per window
  ASSERT_EQ(single.size(), 4u);
  EXPECT_EQ(write_back(single, 4)[3].window, 3);
  EXPECT_THROW(make_windows(0, 8), std::invalid_argument);
}

TEST(Trajectory, DefaultIntrinsics) {
  Intrinsics k = default_intrinsics(640, 480);
  EXPECT_FLOAT_EQ(k.fx, 800.f);
  EXPECT_FLOAT_EQ(k.cx, 320.f);
  EXPECT_FLOAT_EQ(k.cy, 240.f);
  IntrinsicsFlags flags;
  flags.cx = 300.f;
  Intrinsics file{1000, 1000, 310, 250};
  Intrinsics r = resolve_intrinsics(flags, file, 640, 480);
  EXPECT_FLOAT_EQ(r.fx, 1000.f);
  EXPECT_FLOAT_EQ(r.cx, 300.f);
  EXPECT_FLOAT_EQ(r.cy, 250.f);
  EXPECT_FLOAT_EQ(resolve_intrinsics(flags, std::nullopt, 640, 480).cy, 240.f);
}

TEST(Trajectory, WeakToFullAndDepthChain) {
  CameraSetup cam;
  cam.width = 640;
  cam.height = 480;
  cam.intr = default_intrinsics(640, 480);  // f = 800
  // Box size 200, s = 0.5: b = 100, t_z = 2 * 800 / 100 = 16; centre (420, 190): t_x = u_x + 2,
  // t_y = u_y - 1.
  UpliftWindow w0{{{0.5f, 0.1f, -0.2f, 3.0f, 420, 190}, {0.5f, 0, 0, 3.5f, 320, 240}}, 200};
  UpliftWindow w1{{{0.25f, 0, 0, 10.0f, 320, 240}, {0.5f, 0, 0, 9.0f, 320, 240}}, 200};
  auto weak = uplift({w0, w1}, Uplift::Weak2Full, cam);
  EXPECT_FLOAT_EQ(weak[0][0][2], 16.f);
  EXPECT_FLOAT_EQ(weak[0][0][0], 2.1f);
  EXPECT_FLOAT_EQ(weak[0][0][1], -1.2f);
  EXPECT_FLOAT_EQ(weak[1][0][2], 32.f);
  auto hap = uplift({w0, w1}, Uplift::Haptic, cam);
  EXPECT_FLOAT_EQ(hap[0][0][2], 16.f);   // z0 from weak-to-full
  EXPECT_FLOAT_EQ(hap[0][1][2], 16.5f);  // + (3.5 - 3.0)
  EXPECT_FLOAT_EQ(hap[1][0][2], 16.5f);  // the next window starts at the last d
  EXPECT_FLOAT_EQ(hap[1][1][2], 15.5f);  // + (9 - 10)
  // t_x with b = 2 f / t_z: centre offset 100 px at t_z 16 -> 2 * 100 / 100 = 2.
  EXPECT_FLOAT_EQ(hap[0][0][0], 2.1f);
}

TEST(Trajectory, LeftHandsMirrorTheCentreWithoutMinusOne) {
  CameraSetup cam;
  cam.width = 640;
  cam.height = 480;
  cam.intr = default_intrinsics(640, 480);
  cam.left = true;
  UpliftWindow w{{{0.5f, 0, 0, 0, 420, 240}}, 200};
  // Mirrored centre 640 - 420 = 220: t_x = 2 (220 - 320) / 100 = -2 in the mirrored camera.
  EXPECT_FLOAT_EQ(uplift({w}, Uplift::Weak2Full, cam)[0][0][0], -2.f);
  float p[3] = {0.01f, 0.02f, 0.03f}, out[3];
  to_camera(p, 1, Vec3{-2.f, 0.5f, 16.f}, true, out);
  EXPECT_FLOAT_EQ(out[0], 1.99f);  // mirrored back: -(0.01 - 2)
  EXPECT_FLOAT_EQ(out[1], 0.52f);
  EXPECT_FLOAT_EQ(out[2], 16.03f);
  float uv[2];
  float q[3] = {1.f, -0.5f, 4.f};
  project(q, 1, cam.intr, uv);
  EXPECT_FLOAT_EQ(uv[0], 800.f * 0.25f + 320.f);
  EXPECT_FLOAT_EQ(uv[1], -100.f + 240.f);
  EXPECT_EQ(faces_for_side({0, 1, 2, 3, 4, 5}, true), (std::vector<int64_t>{0, 2, 1, 3, 5, 4}));
  EXPECT_EQ(faces_for_side({0, 1, 2}, false), (std::vector<int64_t>{0, 1, 2}));
}

TEST(Preprocess, IdentityCropAndNormalisation) {
  // Centre (128, 128) and side 256 map the frame onto itself.
  cv::Mat img(256, 256, CV_8UC3);
  cv::randu(img, 0, 256);
  cv::Mat p = crop_patch(img, 128, 128, 256, false);
  EXPECT_EQ(cv::norm(p, img, cv::NORM_INF), 0.0);
  cv::Mat full = full_frame_patch(img, false);
  EXPECT_EQ(cv::norm(full, img, cv::NORM_INF), 0.0);
  std::vector<float> t(3 * 256 * 256);
  cv::Mat flat(256, 256, CV_8UC3, cv::Scalar(0, 255, 128));
  normalise_patch(flat, t.data());
  EXPECT_NEAR(t[0], -0.485 / 0.229, 1e-5);
  EXPECT_NEAR(t[256 * 256], (1 - 0.456) / 0.224, 1e-5);
  EXPECT_NEAR(t[2 * 256 * 256 + 1000], (128 / 255.0 - 0.406) / 0.225, 1e-5);
}

TEST(Preprocess, LeftHandsSeeTheMirroredFrameAndTheInputIsUntouched) {
  cv::Mat img(256, 256, CV_8UC3);
  cv::randu(img, 0, 256);
  cv::Mat copy = img.clone();
  // The mirrored frame's centre for c_x = 128 is 256 - 128 - 1 = 127, so the patch is the
  // mirrored frame shifted by one column.
  cv::Mat p = crop_patch(img, 128, 128, 256, true);
  EXPECT_EQ(cv::norm(img, copy, cv::NORM_INF), 0.0);
  cv::Mat mirrored;
  cv::flip(img, mirrored, 1);
  EXPECT_EQ(cv::norm(p.colRange(1, 256), mirrored.colRange(0, 255), cv::NORM_INF), 0.0);
  EXPECT_EQ(cv::norm(p.col(0), cv::NORM_INF), 0.0);  // the new column is the zero border
}
