// The synthetic hand model (SPEC §6): MANO's sizes, a valid model, a closed outward-oriented
// surface, fingertips at the tips, determinism by seed.
#include "model/mano/mano_model.h"
#include "model/mano/mirror.h"
#include "model/mano/synthetic_hand.h"

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <map>
#include <set>

namespace {

using haptic::ManoModel;

ManoModel synth(uint64_t seed) {
  return haptic::mano_from_arrays(haptic::make_synthetic_hand(seed), "mano.", "synthetic");
}

std::array<double, 3> vtx(const ManoModel& m, int v) {
  return {m.v_template[v * 3], m.v_template[v * 3 + 1], m.v_template[v * 3 + 2]};
}

double signed_volume(const std::vector<float>& p, const std::vector<int32_t>& f) {
  double vol = 0;
  for (size_t t = 0; t < f.size(); t += 3) {
    const float* a = &p[f[t] * 3];
    const float* b = &p[f[t + 1] * 3];
    const float* c = &p[f[t + 2] * 3];
    vol += (double(a[0]) * (double(b[1]) * c[2] - double(b[2]) * c[1]) -
            double(a[1]) * (double(b[0]) * c[2] - double(b[2]) * c[0]) +
            double(a[2]) * (double(b[0]) * c[1] - double(b[1]) * c[0])) / 6.0;
  }
  return vol;
}

TEST(SyntheticHand, SizesAndTables) {
  ManoModel m = synth(0);
  EXPECT_EQ(m.V, 778);
  EXPECT_EQ(m.F, 1538);
  EXPECT_EQ(m.J, 16);
  EXPECT_EQ(m.nb, 10);
  EXPECT_EQ(m.P(), 135);
  EXPECT_EQ(m.parents, (std::vector<int32_t>{-1, 0, 1, 2, 0, 4, 5, 0, 7, 8, 0, 10, 11, 0, 13, 14}));
  EXPECT_EQ(m.fingertips, (std::vector<int32_t>{744, 320, 443, 554, 671}));
  EXPECT_EQ(m.joint_map, haptic::mano_default_joint_map());
  EXPECT_NO_THROW(m.validate());
  auto a = haptic::make_synthetic_hand(0);
  EXPECT_EQ(a.at("mano.parents").dtype, haptic::DType::I64);
  EXPECT_EQ(a.at("mano.faces_tensor").dtype, haptic::DType::I64);
  EXPECT_EQ(a.at("mano.posedirs").shape, (std::vector<int64_t>{135, 2334}));
}

TEST(SyntheticHand, ClosedConsistentlyOrientedOutward) {
  ManoModel m = synth(0);
  std::map<std::pair<int, int>, int> directed;
  for (int t = 0; t < m.F; ++t)
    for (int k = 0; k < 3; ++k) {
      int a = m.faces[t * 3 + k], b = m.faces[t * 3 + (k + 1) % 3];
      ASSERT_NE(a, b) << "degenerate triangle " << t;
      ++directed[{a, b}];
    }
  int bad = 0;
  for (auto& [e, n] : directed)
    if (n != 1 || directed.count({e.second, e.first}) == 0 || directed[{e.second, e.first}] != 1) ++bad;
  EXPECT_EQ(bad, 0) << "edges not shared by exactly two triangles in opposite directions";
  std::set<int> used(m.faces.begin(), m.faces.end());
  EXPECT_EQ(int(used.size()), m.V - haptic::kSyntheticHandSpareVertices);
  // Euler characteristic of one closed sphere.
  EXPECT_EQ(int(used.size()) - int(directed.size() / 2) + m.F, 2);
  const double vol = signed_volume(m.v_template, m.faces);
  std::printf("signed volume %.1f cm^3\n", vol * 1e6);
  EXPECT_GT(vol, 150e-6);  // a hand is a few hundred cm^3
  EXPECT_LT(vol, 800e-6);
  // Mirroring for a left hand keeps the surface outward: the volume keeps its sign.
  std::vector<float> p = m.v_template;
  haptic::mirror_points_x(p);
  std::vector<int32_t> f = haptic::reversed_winding(m.faces);
  EXPECT_NEAR(signed_volume(p, f), vol, 1e-9);
  EXPECT_NEAR(signed_volume(p, m.faces), -vol, 1e-9);
}

TEST(SyntheticHand, FingertipsAreTheExtremesOfTheirFingers) {
  ManoModel m = synth(0);
  // thumb, index, middle, ring, pinky: their distal joints.
  const int distal[5] = {15, 3, 6, 12, 9};
  std::vector<std::array<double, 3>> J(m.J, {0, 0, 0});
  for (int j = 0; j < m.J; ++j)
    for (int v = 0; v < m.V; ++v)
      for (int c = 0; c < 3; ++c) J[j][c] += double(m.J_regressor[j * m.V + v]) * m.v_template[v * 3 + c];
  for (int f = 0; f < 5; ++f) {
    const int tip = m.fingertips[f], dj = distal[f];
    auto t = vtx(m, tip);
    std::array<double, 3> dir{t[0] - J[dj][0], t[1] - J[dj][1], t[2] - J[dj][2]};
    const double tproj = dir[0] * t[0] + dir[1] * t[1] + dir[2] * t[2];
    int count = 0;
    for (int v = 0; v < m.V; ++v) {
      int arg = 0;
      for (int j = 1; j < m.J; ++j)
        if (m.lbs_weights[v * m.J + j] > m.lbs_weights[v * m.J + arg]) arg = j;
      if (arg != dj) continue;
      ++count;
      auto p = vtx(m, v);
      EXPECT_LE(dir[0] * p[0] + dir[1] * p[1] + dir[2] * p[2], tproj + 1e-12)
          << "vertex " << v << " lies beyond fingertip " << tip;
    }
    EXPECT_GT(count, 10) << "finger " << f << " has almost no distal vertices";
    int arg = 0;
    for (int j = 1; j < m.J; ++j)
      if (m.lbs_weights[tip * m.J + j] > m.lbs_weights[tip * m.J + arg]) arg = j;
    EXPECT_EQ(arg, dj) << "fingertip " << tip << " is not skinned to its distal joint";
  }
}

TEST(SyntheticHand, RegressorAndWeights) {
  ManoModel m = synth(3);
  // The regressor reproduces plausible joints: the wrist behind the knuckles, fingers ahead.
  auto joint = [&](int j) {
    std::array<double, 3> r{0, 0, 0};
    for (int v = 0; v < m.V; ++v)
      for (int c = 0; c < 3; ++c) r[c] += double(m.J_regressor[j * m.V + v]) * m.v_template[v * 3 + c];
    return r;
  };
  auto w = joint(0);
  for (int j : {1, 4, 7, 10}) EXPECT_GT(joint(j)[0] - w[0], 0.06) << "knuckle " << j;
  for (int j = 1; j < m.J; ++j) {
    auto a = joint(j), p = joint(m.parents[j]);
    double d = std::sqrt((a[0] - p[0]) * (a[0] - p[0]) + (a[1] - p[1]) * (a[1] - p[1]) + (a[2] - p[2]) * (a[2] - p[2]));
    EXPECT_GT(d, 0.015) << "bone " << j;
    EXPECT_LT(d, 0.11) << "bone " << j;
  }
  for (float x : m.J_regressor) EXPECT_GE(x, 0.f);
  for (float x : m.lbs_weights) EXPECT_GE(x, 0.f);
  // Small bases: millimetres per unit.
  double smax = 0, pmax = 0;
  for (float x : m.shapedirs) smax = std::max(smax, double(std::abs(x)));
  for (float x : m.posedirs) pmax = std::max(pmax, double(std::abs(x)));
  EXPECT_GT(smax, 1e-4);
  EXPECT_LT(smax, 0.01);
  EXPECT_GT(pmax, 1e-5);
  EXPECT_LT(pmax, 0.01);
}

TEST(SyntheticHand, DeterministicBySeed) {
  auto a = haptic::make_synthetic_hand(7), b = haptic::make_synthetic_hand(7), c = haptic::make_synthetic_hand(8);
  ASSERT_EQ(a.size(), b.size());
  for (auto& [k, v] : a) EXPECT_EQ(v.bytes, b.at(k).bytes) << k;
  EXPECT_NE(a.at("mano.v_template").bytes, c.at("mano.v_template").bytes);
  EXPECT_NE(a.at("mano.shapedirs").bytes, c.at("mano.shapedirs").bytes);
  for (uint64_t s : {1, 2, 12345}) EXPECT_NO_THROW(synth(s)) << "seed " << s;
}

}  // namespace
