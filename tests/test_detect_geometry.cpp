// The tracker's MediaPipe calculators on hand-built cases: anchors, palm decoding, weighted NMS,
// letterbox removal, the palm and landmark ROIs, landmark projection and the ROI warp. The
// comparison with an independent Python port on random raw outputs is
// tests/py/test_detect_calculators.py.
#include "host/detect/hand_landmarks.h"
#include "host/detect/image_to_tensor.h"
#include "host/detect/palm_anchors.h"
#include "host/detect/palm_detections.h"
#include "tests/testutil.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

using namespace haptic::detect;

namespace {

constexpr float kPi = std::numbers::pi_v<float>;

PalmRaw empty_palm_raw() {
  PalmRaw r;
  r.regressors.assign(size_t(kPalmAnchors) * kPalmCoords, 0.f);
  r.logits.assign(kPalmAnchors, -20.f);
  return r;
}

PalmDetection det(float x1, float y1, float x2, float y2, float score, float kp = 0) {
  PalmDetection d;
  d.xmin = x1, d.ymin = y1, d.width = x2 - x1, d.height = y2 - y1, d.score = score;
  d.keypoints.fill(kp);
  return d;
}

}  // namespace

TEST(PalmAnchors, CountAndCentresFollowTheTwoGrids) {
  const auto& a = palm_anchors();
  ASSERT_EQ(a.size(), 2016u);
  // Stride 8: 24x24 cells, 2 anchors each, row-major (y outer).
  EXPECT_FLOAT_EQ(a[0].x, 0.5f / 24); EXPECT_FLOAT_EQ(a[0].y, 0.5f / 24);
  EXPECT_FLOAT_EQ(a[1].x, 0.5f / 24); EXPECT_FLOAT_EQ(a[1].y, 0.5f / 24);
  EXPECT_FLOAT_EQ(a[2].x, 1.5f / 24); EXPECT_FLOAT_EQ(a[2].y, 0.5f / 24);
  EXPECT_FLOAT_EQ(a[48].x, 0.5f / 24); EXPECT_FLOAT_EQ(a[48].y, 1.5f / 24);
  EXPECT_FLOAT_EQ(a[1151].x, 23.5f / 24); EXPECT_FLOAT_EQ(a[1151].y, 23.5f / 24);
  // Stride 16: 12x12 cells, 6 anchors each (three layers share the grid).
  for (int i = 1152; i < 1158; ++i) {
    EXPECT_FLOAT_EQ(a[i].x, 0.5f / 12);
    EXPECT_FLOAT_EQ(a[i].y, 0.5f / 12);
  }
  EXPECT_FLOAT_EQ(a[1158].x, 1.5f / 12);
  EXPECT_FLOAT_EQ(a[2015].x, 11.5f / 12); EXPECT_FLOAT_EQ(a[2015].y, 11.5f / 12);
}

TEST(PalmDecode, BoxesKeypointsScoresAndRejects) {
  PalmRaw raw = empty_palm_raw();
  const auto& a = palm_anchors();
  // Anchor 100: box centre offset (19.2, -9.6) px, size 38.4 x 19.2 px, keypoint k at (k, -k) px.
  float* r = &raw.regressors[100 * kPalmCoords];
  r[0] = 19.2f, r[1] = -9.6f, r[2] = 38.4f, r[3] = 19.2f;
  for (int k = 0; k < 7; ++k) r[4 + 2 * k] = float(k), r[5 + 2 * k] = -float(k);
  raw.logits[100] = 1000.f;  // clipped to 100: score 1
  raw.logits[200] = 0.f;     // score exactly 0.5 >= 0.5: kept
  raw.logits[300] = -0.01f;  // just below: dropped
  raw.logits[400] = 5.f;     // negative width: dropped
  raw.regressors[400 * kPalmCoords + 2] = -1.f;
  raw.logits[500] = NAN;     // never kept
  raw.logits[600] = 5.f;     // NaN height: dropped
  raw.regressors[600 * kPalmCoords + 3] = NAN;
  auto d = decode_palms(raw);
  ASSERT_EQ(d.size(), 2u);
  EXPECT_FLOAT_EQ(d[0].score, 1.f);
  EXPECT_NEAR(d[0].xmin, a[100].x + 0.1f - 0.1f, 1e-6);
  EXPECT_NEAR(d[0].ymin, a[100].y - 0.05f - 0.05f, 1e-6);
  EXPECT_NEAR(d[0].width, 0.2f, 1e-6);
  EXPECT_NEAR(d[0].height, 0.1f, 1e-6);
  EXPECT_NEAR(d[0].keypoints[6], a[100].x + 3 / 192.f, 1e-6);
  EXPECT_NEAR(d[0].keypoints[7], a[100].y - 3 / 192.f, 1e-6);
  EXPECT_FLOAT_EQ(d[1].score, 0.5f);
  EXPECT_NEAR(d[1].xmin, a[200].x, 1e-7);
  EXPECT_THROW(decode_palms(PalmRaw{}), std::invalid_argument);
}

TEST(WeightedNms, MergesOverlapsByScoreAndKeepsTheRest) {
  // A (0.9) and B (0.6) overlap with IoU 0.6 > 0.3; C (0.8) is apart; D (0.5) overlaps A with
  // IoU 1/7 < 0.3 and survives on its own.
  std::vector<PalmDetection> in = {det(0, 0, 1, 1, 0.9f, 1.f), det(0.25f, 0, 1.25f, 1, 0.6f, 2.f),
                                   det(3, 3, 4, 4, 0.8f, 5.f), det(0.75f, 0, 1.75f, 1, 0.5f, 7.f)};
  auto out = weighted_nms(in, 0.3f);
  ASSERT_EQ(out.size(), 3u);
  // Weighted by 0.9 and 0.6: xmin = 0.6*0.25/1.5 = 0.1, xmax = (0.9 + 0.6*1.25)/1.5 = 1.1.
  EXPECT_NEAR(out[0].xmin, 0.1f, 1e-6);
  EXPECT_NEAR(out[0].xmin + out[0].width, 1.1f, 1e-6);
  EXPECT_NEAR(out[0].ymin, 0.f, 1e-6);
  EXPECT_NEAR(out[0].height, 1.f, 1e-6);
  EXPECT_NEAR(out[0].keypoints[3], (0.9f * 1 + 0.6f * 2) / 1.5f, 1e-6);
  EXPECT_FLOAT_EQ(out[0].score, 0.9f);  // the best one's score, not a mean
  EXPECT_FLOAT_EQ(out[1].score, 0.8f);
  EXPECT_FLOAT_EQ(out[1].xmin, 3.f);
  EXPECT_FLOAT_EQ(out[2].score, 0.5f);
  EXPECT_FLOAT_EQ(out[2].xmin, 0.75f);
  // A box without area matches nothing, not even itself: MediaPipe outputs it and stops.
  auto degenerate = weighted_nms({det(0, 0, 0, 1, 0.9f), det(2, 2, 3, 3, 0.8f)}, 0.3f);
  ASSERT_EQ(degenerate.size(), 1u);
  EXPECT_FLOAT_EQ(degenerate[0].score, 0.9f);
}

TEST(PalmToRect, UprightAndSidewaysPalmsOnAWideImage) {
  // 200x100 image; box centre (0.5, 0.5), 0.2 x 0.2 (40 x 20 px).
  PalmDetection d = det(0.4f, 0.4f, 0.6f, 0.6f, 1.f);
  d.keypoints[0] = 0.5f, d.keypoints[1] = 0.6f;  // wrist below
  d.keypoints[4] = 0.5f, d.keypoints[5] = 0.4f;  // middle MCP above: upright, rotation 0
  NormRect r = palm_to_rect(d, 200, 100);
  EXPECT_NEAR(r.rot, 0.f, 1e-6);
  EXPECT_NEAR(r.cx, 0.5f, 1e-6);
  EXPECT_NEAR(r.cy, 0.5f - 0.5f * 0.2f, 1e-6);  // shifted half a box up
  EXPECT_NEAR(r.w, 40.f / 200 * 2.6f, 1e-6);     // square of the long side (40 px) x 2.6
  EXPECT_NEAR(r.h, 40.f / 100 * 2.6f, 1e-6);
  // Fingers pointing to +x: rotation pi/2 and the shift goes to +x, in pixels.
  d.keypoints[0] = 0.45f, d.keypoints[1] = 0.5f;
  d.keypoints[4] = 0.55f, d.keypoints[5] = 0.5f;
  r = palm_to_rect(d, 200, 100);
  EXPECT_NEAR(r.rot, kPi / 2, 1e-6);
  EXPECT_NEAR(r.cx, 0.5f + 0.5f * 0.2f * 100 / 200, 1e-6);  // half the box height (20 px) in x
  EXPECT_NEAR(r.cy, 0.5f, 1e-6);
  // Pointing down: rotation pi, normalised to [-pi, pi).
  d.keypoints[0] = 0.5f, d.keypoints[1] = 0.4f;
  d.keypoints[4] = 0.5f, d.keypoints[5] = 0.6f;
  EXPECT_NEAR(std::fabs(palm_to_rect(d, 200, 100).rot), kPi, 1e-6);
}

TEST(NormRect, NormalizeRadiansAndIou) {
  EXPECT_NEAR(normalize_radians(3 * kPi / 2), -kPi / 2, 1e-6);
  EXPECT_NEAR(normalize_radians(-3 * kPi / 2), kPi / 2, 1e-6);
  EXPECT_NEAR(normalize_radians(0.3f), 0.3f, 1e-7);
  EXPECT_NEAR(box_iou({0, 0, 2, 2}, {1, 0, 3, 2}), 2.f / 6.f, 1e-7);
  EXPECT_EQ(box_iou({0, 0, 1, 1}, {1, 0, 2, 1}), 0.f);  // touching
  EXPECT_EQ(box_iou({0, 0, 1, 1}, {2, 2, 3, 3}), 0.f);
  // Rotation is ignored by the association's rectangle.
  AaBox b = unrotated_box({0.5f, 0.5f, 0.2f, 0.4f, 1.0f});
  EXPECT_FLOAT_EQ(b.x1, 0.4f); EXPECT_FLOAT_EQ(b.y2, 0.7f);
}

TEST(LetterboxRemoval, MapsTensorToImage) {
  std::vector<PalmDetection> d = {det(0.25f, 0.5f, 0.75f, 0.75f, 1.f, 0.5f)};
  remove_letterbox(d, {0.f, 0.25f, 0.f, 0.25f});
  EXPECT_NEAR(d[0].xmin, 0.25f, 1e-7);
  EXPECT_NEAR(d[0].ymin, 0.5f, 1e-7);
  EXPECT_NEAR(d[0].height, 0.5f, 1e-7);
  EXPECT_NEAR(d[0].keypoints[0], 0.5f, 1e-7);
  EXPECT_NEAR(d[0].keypoints[1], 0.5f, 1e-7);
}

TEST(ProjectLandmarks, CropToImageWithRotationZAndWorld) {
  LandmarkRaw raw{};
  raw.xyz[0] = 112, raw.xyz[1] = 112, raw.xyz[2] = 22.4f;  // crop centre, z = 0.25 after /224/0.4
  raw.xyz[3] = 224, raw.xyz[4] = 112;                        // middle of the crop's right edge
  raw.world[0] = 1, raw.world[1] = 0, raw.world[2] = 0.3f;
  raw.presence = 0.7f, raw.handedness = 0.2f;
  HandLandmarks lm = project_landmarks(raw, {0.5f, 0.5f, 0.5f, 0.5f, 0.f}, {});
  EXPECT_NEAR(lm.norm[0], 0.5f, 1e-6); EXPECT_NEAR(lm.norm[1], 0.5f, 1e-6);
  EXPECT_NEAR(lm.norm[2], 0.125f, 1e-6);  // z x roi width
  EXPECT_NEAR(lm.norm[3], 0.75f, 1e-6); EXPECT_NEAR(lm.norm[4], 0.5f, 1e-6);
  EXPECT_FLOAT_EQ(lm.presence, 0.7f);
  lm = project_landmarks(raw, {0.5f, 0.5f, 0.5f, 0.5f, kPi / 2}, {});
  EXPECT_NEAR(lm.norm[3], 0.5f, 1e-6); EXPECT_NEAR(lm.norm[4], 0.75f, 1e-6);
  EXPECT_NEAR(lm.world[0], 0.f, 1e-6); EXPECT_NEAR(lm.world[1], 1.f, 1e-6);
  EXPECT_NEAR(lm.world[2], 0.3f, 1e-7);
  // Letterbox removal: a crop padded left/right by 0.25 (z scales as x).
  lm = project_landmarks(raw, {0.5f, 0.5f, 0.5f, 0.5f, 0.f}, {0.25f, 0.f, 0.25f, 0.f});
  EXPECT_NEAR(lm.norm[3], 0.5f + 1.0f * 0.5f, 1e-6);  // (1 - 0.25) / 0.5 = 1.5 -> (1.5-0.5)*0.5+0.5
  EXPECT_NEAR(lm.norm[2], 0.25f / 0.5f * 0.5f, 1e-6);
  EXPECT_TRUE(hand_present(0.51f));
  EXPECT_FALSE(hand_present(0.5f));  // strict
  EXPECT_TRUE(handedness_is_right(0.9f));
  EXPECT_FALSE(handedness_is_right(0.1f));
}

namespace {

// An upright hand on a 100x100 image (pixels / 100): wrist (50, 80); the subset's box is
// x 30..60, y 40..80.
std::array<float, 63> upright_hand() {
  std::array<float, 63> n{};
  auto set = [&](int k, float x, float y) { n[3 * k] = x / 100, n[3 * k + 1] = y / 100; };
  for (int k = 0; k < 21; ++k) set(k, 50, 60);  // fingertips and DIPs: inside, unused
  set(0, 50, 80);
  set(1, 40, 70), set(2, 35, 65), set(3, 30, 60);
  set(5, 45, 50), set(6, 45, 40), set(9, 50, 50), set(10, 50, 40);
  set(13, 55, 50), set(14, 55, 40), set(17, 60, 52), set(18, 60, 45);
  set(4, 0, 0), set(8, 99, 0), set(12, 0, 99), set(16, 99, 99), set(20, 10, 10);  // not in the subset
  return n;
}

}  // namespace

TEST(LandmarksToRect, UprightHandAndRotationInvariance) {
  const auto n = upright_hand();
  NormRect r = landmarks_to_rect(n, 100, 100);
  EXPECT_NEAR(r.rot, 0.f, 1e-6);
  // Box centre (45, 60) px, 30 x 40 px; shift -0.1 x 40 px up; square of 40 px x 2.
  EXPECT_NEAR(r.cx, 0.45f, 1e-6);
  EXPECT_NEAR(r.cy, 0.60f - 0.04f, 1e-6);
  EXPECT_NEAR(r.w, 0.8f, 1e-6);
  EXPECT_NEAR(r.h, 0.8f, 1e-6);
  // The same hand turned by phi about (50, 50) gives the same rectangle turned by phi.
  for (float phi : {0.7f, -2.0f, 2.9f}) {
    std::array<float, 63> m = n;
    const float c = std::cos(phi), s = std::sin(phi);
    for (int k = 0; k < 21; ++k) {
      const float x = n[3 * k] - 0.5f, y = n[3 * k + 1] - 0.5f;
      m[3 * k] = 0.5f + c * x - s * y;
      m[3 * k + 1] = 0.5f + s * x + c * y;
    }
    NormRect q = landmarks_to_rect(m, 100, 100);
    SCOPED_TRACE(phi);
    EXPECT_NEAR(normalize_radians(q.rot - phi), 0.f, 1e-5);
    const float x = r.cx - 0.5f, y = r.cy - 0.5f;
    EXPECT_NEAR(q.cx, 0.5f + c * x - s * y, 1e-5);
    EXPECT_NEAR(q.cy, 0.5f + s * x + c * y, 1e-5);
    EXPECT_NEAR(q.w, 0.8f, 1e-5);
  }
}

TEST(ImageToTensor, WholeImageIsExactAndLetterboxed) {
  // A 96x48 RGB image: padded to 96x96 (top/bottom 0.25), then warped to 96x96 unscaled, so every
  // tensor pixel is an image pixel (the half-pixel convention maps integer to integer).
  cv::Mat rgb(48, 96, CV_8UC3);
  auto v = haptic::test::random_floats(size_t(48) * 96 * 3, 7, 0.f, 255.f);
  for (int i = 0; i < 48 * 96 * 3; ++i) rgb.data[i] = static_cast<uint8_t>(v[i]);
  std::vector<float> t(96 * 96 * 3);
  Letterbox pad = image_to_tensor(rgb, whole_image_roi(96, 48), 96, Border::Zero, t.data());
  EXPECT_FLOAT_EQ(pad.t, 0.25f); EXPECT_FLOAT_EQ(pad.b, 0.25f);
  EXPECT_FLOAT_EQ(pad.l, 0.f); EXPECT_FLOAT_EQ(pad.r, 0.f);
  int bad = 0;
  for (int y = 0; y < 96; ++y)
    for (int x = 0; x < 96; ++x)
      for (int c = 0; c < 3; ++c) {
        const float want = (y >= 24 && y < 72) ? rgb.at<cv::Vec3b>(y - 24, x)[c] / 255.f : 0.f;
        bad += std::fabs(t[(y * 96 + x) * 3 + c] - want) > 1e-6f;
      }
  EXPECT_EQ(bad, 0);
}

TEST(ImageToTensor, RotatedRoiFollowsTheAffineMapAndBorders) {
  // A smooth image (linear ramps) so OpenCV's 1/32-pixel fixed-point bilinear is within one
  // 8-bit step of the exact value: the map of DETECTOR.md §3 is
  // src = c + R(rot) [(u/S - 0.5) w, (v/S - 0.5) h] for integer u, v.
  const int W = 160, H = 120;
  cv::Mat rgb(H, W, CV_8UC3);
  auto f = [](float x, float y, int c) { return c == 0 ? x : c == 1 ? y * 1.5f : 40.f + 0.5f * (x + y); };
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x)
      for (int c = 0; c < 3; ++c) rgb.at<cv::Vec3b>(y, x)[c] = static_cast<uint8_t>(std::lround(f(x, y, c)));
  const int S = 32;
  const PixelRoi roi{80.f, 60.f, 50.f, 50.f, 0.6f};
  std::vector<float> t(S * S * 3);
  image_to_tensor(rgb, roi, S, Border::Replicate, t.data());
  const float c = std::cos(roi.rot), s = std::sin(roi.rot);
  double worst = 0;
  for (int v = 0; v < S; ++v)
    for (int u = 0; u < S; ++u) {
      const float dx = (u / float(S) - 0.5f) * roi.w, dy = (v / float(S) - 0.5f) * roi.h;
      const float sx = roi.cx + c * dx - s * dy, sy = roi.cy + s * dx + c * dy;
      for (int ch = 0; ch < 3; ++ch)
        worst = std::max(worst, double(std::fabs(t[(v * S + u) * 3 + ch] * 255.f - f(sx, sy, ch))));
    }
  // Rounding of the image (0.5) and of the warp's output (0.5), plus the 1/32-px position grid
  // times the steepest ramp (1.5 / 32): under 1.1 levels.
  EXPECT_LT(worst, 1.1);
  // Off the right edge: zeros for the palm's border, the edge column for the landmarks'.
  const PixelRoi off{float(W), 60.f, 40.f, 40.f, 0.f};
  image_to_tensor(rgb, off, S, Border::Zero, t.data());
  EXPECT_EQ(t[(16 * S + 31) * 3 + 0], 0.f);
  image_to_tensor(rgb, off, S, Border::Replicate, t.data());
  EXPECT_NEAR(t[(16 * S + 31) * 3 + 0] * 255.f, float(W - 1), 0.5f);
  EXPECT_THROW(image_to_tensor(rgb, {80, 60, 0, 10, 0}, S, Border::Zero, t.data()), std::invalid_argument);
}
