// Gap filling, the centre/scale representation, the official smoothing's properties and the
// crop sides (SPEC §3.1-3.3). The bit-for-bit comparison with torch.optim.AdamW is in
// tests/py/test_pipeline_refs.py; these check the rules on hand-computed cases.
#include "host/track_boxes.h"
#include "tests/testutil.h"

#include <gtest/gtest.h>

#include <cmath>

using namespace haptic;

namespace {

double second_diff_norm(const std::vector<float>& x) {
  double s = 0;
  for (size_t t = 1; t + 1 < x.size() / 2; ++t)
    for (int j = 0; j < 2; ++j) {
      double a = double(x[2 * (t + 1) + j]) - 2.0 * x[2 * t + j] + x[2 * (t - 1) + j];
      s += a * a;
    }
  return std::sqrt(s);
}

}  // namespace

TEST(FillGaps, InterpolatesCentreAndSizeAndHoldsTheEnds) {
  std::vector<std::optional<Box>> b(7);
  b[1] = Box{0, 0, 10, 10};
  b[3] = Box{40, 0, 60, 20};  // centre (50, 10), size 20
  b[4] = Box{40, 0, 60, 20};
  b[5] = Box{40, 0, 60, 20};
  std::string why;
  auto f = fill_gaps(b, &why);
  ASSERT_TRUE(f.has_value()) << why;
  // Frame 2 is halfway: centre (27.5, 7.5), size 15.
  EXPECT_FLOAT_EQ(f->boxes[2].x1, 20.f);
  EXPECT_FLOAT_EQ(f->boxes[2].y1, 0.f);
  EXPECT_FLOAT_EQ(f->boxes[2].x2, 35.f);
  EXPECT_FLOAT_EQ(f->boxes[2].y2, 15.f);
  // Before the first and after the last box: the nearest box.
  EXPECT_FLOAT_EQ(f->boxes[0].x2, 10.f);
  EXPECT_FLOAT_EQ(f->boxes[6].x1, 40.f);
  EXPECT_EQ(f->valid, (std::vector<bool>{false, true, false, true, true, true, false}));
}

TEST(FillGaps, InterpolatesLinearlyOverLongGaps) {
  std::vector<std::optional<Box>> b(5);
  b[0] = Box{0, 0, 4, 4};      // centre 2, size 4
  b[1] = b[0];
  b[4] = Box{96, 8, 108, 20};  // centre (102, 14), size 12; 3 of 5 frames have a box
  auto f = fill_gaps(b);
  ASSERT_TRUE(f.has_value());
  // Frames 2, 3 between frame 1 (centre 2, size 4) and frame 4: 1/3 and 2/3 of the way.
  for (int t : {2, 3}) {
    double u = (t - 1) / 3.0;
    double cx = 2 + u * 100, cy = 2 + u * 12, s = 4 + u * 8;
    EXPECT_NEAR(f->boxes[t].x1, cx - s / 2, 1e-5);
    EXPECT_NEAR(f->boxes[t].y2, cy + s / 2, 1e-5);
  }
}

TEST(FillGaps, SkipsTracksWithBoxesInFewerThanHalfTheFrames) {
  std::vector<std::optional<Box>> b(5);
  b[0] = b[4] = Box{0, 0, 4, 4};
  std::string why;
  EXPECT_FALSE(fill_gaps(b, &why).has_value());
  EXPECT_NE(why.find("2 of 5"), std::string::npos) << why;
  b.resize(4);  // 2 of 4: exactly half is kept
  b[3] = std::nullopt;
  b[1] = Box{0, 0, 4, 4};
  EXPECT_TRUE(fill_gaps(b).has_value());
  EXPECT_FALSE(fill_gaps(std::vector<std::optional<Box>>(3)).has_value());
  EXPECT_FALSE(fill_gaps({}).has_value());
}

// --min-track-frames: the fraction is the user's; a track without any box is never kept.
TEST(FillGaps, MinTrackFramesLowersTheRule) {
  std::vector<std::optional<Box>> b(10);
  b[2] = b[3] = b[7] = Box{0, 0, 4, 4};
  std::string why;
  EXPECT_FALSE(fill_gaps(b, &why).has_value());
  EXPECT_NE(why.find("3 of 10 frames (fewer than half, --min-track-frames 0.5)"), std::string::npos) << why;
  EXPECT_TRUE(fill_gaps(b, nullptr, 0.3).has_value());
  EXPECT_FALSE(fill_gaps(b, &why, 0.35).has_value());
  EXPECT_NE(why.find("fewer than 35%, --min-track-frames 0.35"), std::string::npos) << why;
  EXPECT_FALSE(fill_gaps(std::vector<std::optional<Box>>(4), nullptr, 0.01).has_value());
}

TEST(CentreScale, OfficialRepresentation) {
  CentreScale cs = centre_scale({Box{10, 20, 110, 70}});
  EXPECT_FLOAT_EQ(cs.centre[0], 60.f);
  EXPECT_FLOAT_EQ(cs.centre[1], 45.f);
  EXPECT_FLOAT_EQ(cs.scale[0], 1.5f);   // 100 * 1.5 / 100
  EXPECT_FLOAT_EQ(cs.scale[1], 0.75f);  // 50 * 1.5 / 100
  // side = 200 max(sigma) = 3 max(w, h), times --box-scale.
  EXPECT_FLOAT_EQ(crop_sides(cs, 1.0f)[0], 300.f);
  EXPECT_FLOAT_EQ(crop_sides(cs, 2.0f / 3.0f)[0], 200.f);
}

TEST(Smoothing, StraightConstantTrackIsAFixedPoint) {
  // Zero second differences and zero offsets: every norm is 0 and its gradient is taken as 0,
  // so nothing moves (a 0/0 would turn everything into NaN).
  std::vector<Box> boxes;
  for (int t = 0; t < 12; ++t) boxes.push_back(Box{float(4 * t), 10, float(4 * t + 64), 74});
  CentreScale in = centre_scale(boxes);
  CentreScale out = smooth_official(in);
  EXPECT_EQ(out.centre, in.centre);
  EXPECT_EQ(out.scale, in.scale);
}

TEST(Smoothing, ShortTracksAreUnchanged) {
  for (int n : {1, 2}) {
    std::vector<Box> boxes(n, Box{0, 0, 50, 60});
    if (n == 2) boxes[1] = Box{5, 3, 70, 60};
    CentreScale in = centre_scale(boxes);
    CentreScale out = smooth_official(in);
    EXPECT_EQ(out.centre, in.centre) << n;
    EXPECT_EQ(out.scale, in.scale) << n;
  }
}

TEST(Smoothing, ReducesJitterAndMovesLittle) {
  const uint64_t seed = 7;
  SCOPED_TRACE("seed " + std::to_string(seed));
  auto noise = test::random_floats(200, seed, -4.f, 4.f);
  std::vector<Box> boxes;
  for (int t = 0; t < 50; ++t) {
    float cx = 300 + 2.0f * t + noise[t], cy = 200 + noise[50 + t];
    float w = 80 + noise[100 + t], h = 90 + noise[150 + t];
    boxes.push_back(Box{cx - w / 2, cy - h / 2, cx + w / 2, cy + h / 2});
  }
  CentreScale in = centre_scale(boxes);
  CentreScale out = smooth_official(in);
  EXPECT_LT(second_diff_norm(out.centre), 0.9 * second_diff_norm(in.centre));
  EXPECT_LT(second_diff_norm(out.scale), 0.5 * second_diff_norm(in.scale));
  // Adam moves a value by at most lr (1 - beta1) / sqrt(1 - beta2) = 3.17e-3 per step.
  for (size_t i = 0; i < in.centre.size(); ++i) {
    EXPECT_LE(std::fabs(out.centre[i] - in.centre[i]), 3.17f);
    EXPECT_LE(std::fabs(out.scale[i] - in.scale[i]), 3.17f);
    EXPECT_TRUE(std::isfinite(out.centre[i]) && std::isfinite(out.scale[i]));
  }
  CentreScale none = smooth(in, BoxSmoothing::None);
  EXPECT_EQ(none.centre, in.centre);
  EXPECT_EQ(none.scale, in.scale);
}

TEST(WindowBoxSize, MeanOverSlotsIncludingPaddedCopies) {
  std::vector<float> sides = {100, 200, 300, 400};
  EXPECT_FLOAT_EQ(window_box_size(sides, {0, 1, 2, 3}), 250.f);
  // Padded window: the last frame counts once per slot it fills.
  EXPECT_FLOAT_EQ(window_box_size(sides, {2, 3, 3, 3}), 375.f);
  EXPECT_THROW(window_box_size(sides, {}), std::invalid_argument);
}
