// Trajectory metrics on hand-made cases whose answers are known in closed form (the NumPy
// comparison on random data is tests/py/test_eval_numpy.py).
#include "host/metrics/similarity.h"
#include "host/metrics/trajectory_metrics.h"

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

namespace hm = haptic::metrics;

namespace {

constexpr int64_t kJ = 21;

Eigen::Matrix3Xd random_points(Eigen::Index n, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> d(0.0, 0.05);
  Eigen::Matrix3Xd m(3, n);
  for (Eigen::Index i = 0; i < m.size(); ++i) m.data()[i] = d(rng);
  return m;
}

Eigen::Matrix3d rotation(double angle, Eigen::Vector3d axis) {
  return Eigen::AngleAxisd(angle, axis.normalized()).toRotationMatrix();
}

// A moving random hand: a base pose that drifts, turns and flexes smoothly over time.
hm::Trajectory random_trajectory(int64_t frames, uint64_t seed) {
  hm::Trajectory tr;
  tr.frames = frames;
  tr.joints = kJ;
  const Eigen::Matrix3Xd base = random_points(kJ, seed);
  const Eigen::Matrix3Xd noise = random_points(kJ * frames, seed + 1) * 0.05;
  for (int64_t t = 0; t < frames; ++t) {
    const Eigen::Matrix3d R = rotation(0.02 * double(t), Eigen::Vector3d(0.3, 1.0, 0.2));
    const Eigen::Vector3d c(0.001 * double(t), -0.002 * double(t), 0.5 + 0.0005 * double(t * t) / 10);
    const Eigen::Matrix3Xd x = (R * (base + noise.middleCols(t * kJ, kJ))).colwise() + c;
    tr.xyz.insert(tr.xyz.end(), x.data(), x.data() + x.size());
  }
  return tr;
}

hm::Trajectory transformed(const hm::Trajectory& tr, const hm::Similarity& s) {
  hm::Trajectory out = tr;
  Eigen::Map<Eigen::Matrix3Xd> all(out.xyz.data(), 3, tr.frames * tr.joints);
  all = s.apply(Eigen::Matrix3Xd(all));
  return out;
}

double value(const hm::ClipMetrics& c, const std::string& key) {
  auto it = c.values.find(key);
  EXPECT_NE(it, c.values.end()) << key;
  return it == c.values.end() ? std::numeric_limits<double>::quiet_NaN() : it->second;
}

// The valid frames of `tr` only, in order.
hm::Trajectory compacted(const hm::Trajectory& tr, const std::vector<uint8_t>& valid) {
  hm::Trajectory out;
  out.joints = tr.joints;
  for (int64_t t = 0; t < tr.frames; ++t)
    if (valid[t]) {
      out.xyz.insert(out.xyz.end(), tr.xyz.begin() + t * kJ * 3, tr.xyz.begin() + (t + 1) * kJ * 3);
      ++out.frames;
    }
  return out;
}

}  // namespace

TEST(Similarity, RecoversAKnownTransform) {
  const Eigen::Matrix3Xd src = random_points(50, 11);
  hm::Similarity truth;
  truth.scale = 1.7;
  truth.rotation = rotation(2.1, Eigen::Vector3d(1, -2, 0.5));
  truth.translation = Eigen::Vector3d(0.3, -0.1, 2.0);
  const hm::Similarity fit = hm::fit_similarity(src, truth.apply(src));
  EXPECT_NEAR(fit.scale, truth.scale, 1e-12);
  EXPECT_LT((fit.rotation - truth.rotation).norm(), 1e-12);
  EXPECT_LT((fit.translation - truth.translation).norm(), 1e-12);
}

TEST(Similarity, AgreesWithEigenUmeyamaOnNoisyData) {
  const Eigen::Matrix3Xd src = random_points(40, 21);
  const Eigen::Matrix3Xd dst = (2.0 * rotation(0.7, Eigen::Vector3d(0, 1, 1)) * src).colwise() +
                               Eigen::Vector3d(1, 2, 3);
  const Eigen::Matrix3Xd noisy = dst + random_points(40, 23) * 0.3;
  const hm::Similarity fit = hm::fit_similarity(src, noisy);
  const Eigen::Matrix4d ref = Eigen::umeyama(src, noisy, true);
  EXPECT_LT((fit.scale * fit.rotation - ref.topLeftCorner<3, 3>()).norm(), 1e-10);
  EXPECT_LT((fit.translation - ref.topRightCorner<3, 1>()).norm(), 1e-10);
}

TEST(Similarity, NeverReturnsAReflection) {
  const Eigen::Matrix3Xd src = random_points(30, 31);
  Eigen::Matrix3Xd mirrored = src;
  mirrored.row(0) *= -1;
  const hm::Similarity fit = hm::fit_similarity(src, mirrored);
  EXPECT_NEAR(fit.rotation.determinant(), 1.0, 1e-12);
  EXPECT_LT((fit.rotation * fit.rotation.transpose() - Eigen::Matrix3d::Identity()).norm(), 1e-12);
  const Eigen::Matrix4d ref = Eigen::umeyama(src, mirrored, true);
  EXPECT_LT((fit.scale * fit.rotation - ref.topLeftCorner<3, 3>()).norm(), 1e-10);
}

TEST(Similarity, WeightsMaskAndCountPoints) {
  Eigen::Matrix3Xd src = random_points(20, 41);
  Eigen::Matrix3Xd dst = (1.3 * rotation(0.4, Eigen::Vector3d(1, 0, 0)) * src).colwise() + Eigen::Vector3d(0, 0, 1);
  dst += random_points(20, 42) * 0.2;
  // A zero weight leaves a wild point out entirely.
  Eigen::Matrix3Xd src_out(3, 21), dst_out(3, 21);
  src_out << src, Eigen::Vector3d(5, 5, 5);
  dst_out << dst, Eigen::Vector3d(-9, 0, 9);
  Eigen::VectorXd w = Eigen::VectorXd::Ones(21);
  w(20) = 0;
  const hm::Similarity a = hm::fit_similarity(src, dst);
  const hm::Similarity b = hm::fit_similarity(src_out, dst_out, w);
  EXPECT_NEAR(a.scale, b.scale, 1e-12);
  EXPECT_LT((a.rotation - b.rotation).norm(), 1e-12);
  EXPECT_LT((a.translation - b.translation).norm(), 1e-12);
  // Weight 2 is the same as the point given twice.
  Eigen::Matrix3Xd src_dup(3, 21), dst_dup(3, 21);
  src_dup << src, src.col(3);
  dst_dup << dst, dst.col(3);
  Eigen::VectorXd w2 = Eigen::VectorXd::Ones(20);
  w2(3) = 2;
  const hm::Similarity c = hm::fit_similarity(src_dup, dst_dup);
  const hm::Similarity d = hm::fit_similarity(src, dst, w2);
  EXPECT_NEAR(c.scale, d.scale, 1e-12);
  EXPECT_LT((c.rotation - d.rotation).norm(), 1e-12);
  EXPECT_LT((c.translation - d.translation).norm(), 1e-12);
  EXPECT_THROW(hm::fit_similarity(src, dst, Eigen::VectorXd::Zero(20)), std::invalid_argument);
  EXPECT_THROW(hm::fit_similarity(src, dst.leftCols(5)), std::invalid_argument);
}

TEST(Similarity, CoincidentSourcePointsGiveTheMeanShift) {
  Eigen::Matrix3Xd src = Eigen::Matrix3Xd::Ones(3, 4);
  const Eigen::Matrix3Xd dst = random_points(4, 51);
  const hm::Similarity fit = hm::fit_similarity(src, dst);
  EXPECT_EQ(fit.scale, 1.0);
  EXPECT_LT((fit.apply(src).col(0) - dst.rowwise().mean()).norm(), 1e-12);
}

TEST(SplitClips, FollowsTheClipRule) {
  auto ranges = [](int64_t frames, int64_t len) {
    std::vector<std::pair<int64_t, int64_t>> r;
    for (auto c : hm::split_clips(frames, len)) r.push_back({c.begin, c.end});
    return r;
  };
  using V = std::vector<std::pair<int64_t, int64_t>>;
  EXPECT_EQ(ranges(0, 60), V{});
  EXPECT_EQ(ranges(1, 60), (V{{0, 1}}));
  EXPECT_EQ(ranges(59, 60), (V{{0, 59}}));
  EXPECT_EQ(ranges(60, 60), (V{{0, 60}}));
  EXPECT_EQ(ranges(61, 60), (V{{0, 61}}));             // one frame left: joins the clip before
  EXPECT_EQ(ranges(62, 60), (V{{0, 60}, {60, 62}}));   // two frames left: a clip of their own
  EXPECT_EQ(ranges(121, 60), (V{{0, 60}, {60, 121}}));
  EXPECT_EQ(ranges(125, 60), (V{{0, 60}, {60, 120}, {120, 125}}));
  EXPECT_EQ(ranges(7, 2), (V{{0, 2}, {2, 4}, {4, 7}}));
  EXPECT_THROW(hm::split_clips(10, 1), std::invalid_argument);
}

TEST(TrajectoryMetrics, IdenticalTrajectoriesGiveZero) {
  const hm::Trajectory gt = random_trajectory(130, 61);
  const hm::TrackMetrics m = hm::evaluate_track(gt, gt, {});
  ASSERT_EQ(m.clips.size(), 3u);
  EXPECT_EQ(m.skipped_clips, 0);
  for (const auto& c : m.clips)
    for (const char* k : {hm::kGa, hm::kFa, hm::kPa, hm::kAcc}) EXPECT_NEAR(value(c, k), 0.0, 1e-12) << k;
}

TEST(TrajectoryMetrics, AKnownSimilarityIsAlignedAway) {
  const hm::Trajectory gt = random_trajectory(75, 71);
  hm::Similarity s;
  s.scale = 0.6;
  s.rotation = rotation(-1.2, Eigen::Vector3d(0.2, 0.9, -0.4));
  s.translation = Eigen::Vector3d(-0.4, 0.25, 1.5);
  const hm::TrackMetrics m = hm::evaluate_track(transformed(gt, s), gt, {});
  ASSERT_EQ(m.clips.size(), 2u);
  for (const auto& c : m.clips)
    for (const char* k : {hm::kGa, hm::kFa, hm::kPa, hm::kAcc}) EXPECT_NEAR(value(c, k), 0.0, 1e-12) << k;
  // Without the alignment the same prediction is far off: the metrics do measure something.
  const hm::Trajectory moved = transformed(gt, s);
  double raw = 0;
  for (size_t i = 0; i < gt.xyz.size(); i += 3)
    raw += std::hypot(moved.xyz[i] - gt.xyz[i], moved.xyz[i + 1] - gt.xyz[i + 1], moved.xyz[i + 2] - gt.xyz[i + 2]);
  EXPECT_GT(raw / double(gt.xyz.size() / 3), 0.5);
}

TEST(TrajectoryMetrics, PerFrameJitterGivesTheExpectedAccNorm) {
  // A still hand predicted with every joint shaken by +-delta along x on alternate frames. With an
  // even number of frames the GA fit keeps the rotation and shrinks by A / (A + delta^2) (A the
  // mean squared distance of the joints from their centroid), and every interior frame's second
  // difference is 4 delta: ACC-NORM = 4 delta A / (A + delta^2).
  const double delta = 0.004;
  const int64_t T = 40;
  const Eigen::Matrix3Xd pose = random_points(kJ, 81);
  hm::Trajectory gt, pred;
  gt.frames = pred.frames = T;
  gt.joints = pred.joints = kJ;
  for (int64_t t = 0; t < T; ++t) {
    Eigen::Matrix3Xd shaken = pose;
    shaken.row(0).array() += (t % 2 ? -delta : delta);
    gt.xyz.insert(gt.xyz.end(), pose.data(), pose.data() + pose.size());
    pred.xyz.insert(pred.xyz.end(), shaken.data(), shaken.data() + shaken.size());
  }
  const double A = (pose.colwise() - pose.rowwise().mean()).colwise().squaredNorm().mean();
  const hm::TrackMetrics m = hm::evaluate_track(pred, gt, {});
  ASSERT_EQ(m.clips.size(), 1u);
  EXPECT_NEAR(value(m.clips[0], hm::kAcc), 4 * delta * A / (A + delta * delta), 1e-12);
  // Per frame the shake is a pure translation, which PA aligns away.
  EXPECT_NEAR(value(m.clips[0], hm::kPa), 0.0, 1e-12);
}

TEST(TrajectoryMetrics, InvalidFramesAreLeftOut) {
  const int64_t T = 50;
  const hm::Trajectory gt = random_trajectory(T, 91);
  hm::Trajectory pred = random_trajectory(T, 92);
  std::vector<uint8_t> valid(T, 1);
  for (int64_t t : {0, 7, 8, 30}) {
    valid[t] = 0;
    for (int64_t i = 0; i < kJ * 3; ++i) pred.xyz[t * kJ * 3 + i] = std::numeric_limits<double>::quiet_NaN();
  }
  // The mask may come from either side; both must give the same.
  hm::Trajectory gt_masked = gt;
  gt_masked.valid = valid;
  hm::Trajectory pred_masked = pred;
  pred_masked.valid = valid;
  const hm::TrackMetrics a = hm::evaluate_track(pred_masked, gt, {});
  const hm::TrackMetrics b = hm::evaluate_track(pred, gt_masked, {});
  const hm::TrackMetrics c = hm::evaluate_track(compacted(pred, valid), compacted(gt, valid), {});
  ASSERT_EQ(a.clips.size(), 1u);
  ASSERT_EQ(c.clips.size(), 1u);
  EXPECT_EQ(a.clips[0].valid_frames, T - 4);
  for (const char* k : {hm::kGa, hm::kFa, hm::kPa}) {
    EXPECT_NEAR(value(a.clips[0], k), value(c.clips[0], k), 1e-12) << k;
    EXPECT_EQ(value(a.clips[0], k), value(b.clips[0], k)) << k;
  }
  EXPECT_TRUE(std::isfinite(value(a.clips[0], hm::kAcc)));
  // Accelerations skip triples that touch an invalid frame, so compaction (which joins frames
  // 6 and 9) changes ACC-NORM.
  EXPECT_NE(value(a.clips[0], hm::kAcc), value(c.clips[0], hm::kAcc));
  {
    const hm::Trajectory pc = compacted(pred, valid), gc = compacted(gt, valid);
    const Eigen::Map<const Eigen::Matrix3Xd> P(pc.xyz.data(), 3, pc.frames * kJ), G(gc.xyz.data(), 3, gc.frames * kJ);
    const Eigen::Matrix3Xd aligned = hm::fit_similarity(P, G).apply(P);
    // Row of compacted frame k for original frame t; triples are centred on 2..5, 10..28, 32..48.
    std::vector<int64_t> row(T, -1);
    for (int64_t t = 0, k = 0; t < T; ++t)
      if (valid[t]) row[t] = k++;
    double sum = 0;
    int64_t count = 0;
    for (int64_t t = 1; t + 1 < T; ++t) {
      if (!valid[t - 1] || !valid[t] || !valid[t + 1]) continue;
      auto acc = [&](const Eigen::Matrix3Xd& x) -> Eigen::Matrix3Xd {
        return x.middleCols(row[t - 1] * kJ, kJ) - 2 * x.middleCols(row[t] * kJ, kJ) + x.middleCols(row[t + 1] * kJ, kJ);
      };
      sum += (acc(aligned) - acc(Eigen::Matrix3Xd(G))).colwise().norm().mean();
      ++count;
    }
    EXPECT_EQ(count, 4 + 19 + 17);
    EXPECT_NEAR(value(a.clips[0], hm::kAcc), sum / double(count), 1e-12);
  }

  // A prediction exact on its valid frames and wild elsewhere scores zero everywhere.
  hm::Trajectory exact = gt;
  exact.valid = valid;
  for (int64_t t = 0; t < T; ++t)
    if (!valid[t])
      for (int64_t i = 0; i < kJ * 3; ++i) exact.xyz[t * kJ * 3 + i] = 1e6;
  const hm::TrackMetrics z = hm::evaluate_track(exact, gt, {});
  for (const char* k : {hm::kGa, hm::kFa, hm::kPa, hm::kAcc}) EXPECT_NEAR(value(z.clips[0], k), 0.0, 1e-12) << k;
}

TEST(TrajectoryMetrics, SparseClipsAreSkippedOrLackAcceleration) {
  const int64_t T = 25;
  const hm::Trajectory gt = random_trajectory(T, 101);
  hm::Trajectory pred = random_trajectory(T, 102);
  pred.valid.assign(T, 0);
  // Clip [0,10): frame 3 only -> skipped. Clip [10,20): frames 12 and 15 -> metrics, no triple.
  // Clip [20,25): all valid.
  pred.valid[3] = 1;
  pred.valid[12] = pred.valid[15] = 1;
  for (int64_t t = 20; t < 25; ++t) pred.valid[t] = 1;
  const hm::TrackMetrics m = hm::evaluate_track(pred, gt, {.clip_length = 10});
  EXPECT_EQ(m.skipped_clips, 1);
  ASSERT_EQ(m.clips.size(), 2u);
  EXPECT_EQ(m.clips[0].range.begin, 10);
  EXPECT_EQ(m.clips[0].values.count(hm::kAcc), 0u);
  EXPECT_GT(value(m.clips[0], hm::kGa), 0.0);
  EXPECT_EQ(m.clips[1].values.count(hm::kAcc), 1u);

  const hm::Summary s = hm::summarize({&m}, 1000.0);
  EXPECT_EQ(s.clips, 2);
  EXPECT_EQ(s.skipped_clips, 1);
  EXPECT_NEAR(*s.means.at(hm::kAcc), 1000.0 * value(m.clips[1], hm::kAcc), 1e-9);
  EXPECT_NEAR(*s.means.at(hm::kGa), 500.0 * (value(m.clips[0], hm::kGa) + value(m.clips[1], hm::kGa)), 1e-9);
}

TEST(TrajectoryMetrics, PckCountsLabelledPointsWithinTheBoxFraction) {
  const int64_t T = 2, J = 5;
  hm::Trajectory tr;
  tr.frames = T;
  tr.joints = J;
  const Eigen::Matrix3Xd joints = random_points(T * J, 111);
  tr.xyz.assign(joints.data(), joints.data() + joints.size());
  hm::Keypoints2D gt, pred;
  gt.boxes = {10, 20, 110, 70, 0, 0, 40, 200};  // longest sides 100 and 200
  gt.uv.assign(T * J * 2, 50.0);
  pred.uv = gt.uv;
  gt.confidence.assign(T * J, 1.0);
  // Frame 0, side 100 -> thresholds 5, 10, 15 px: errors 3, 7, 12, 20 and one unlabelled point.
  const double err0[J] = {3, 7, 12, 20, 1};
  for (int64_t j = 0; j < J; ++j) pred.uv[2 * j] += err0[j];
  gt.confidence[4] = 0;
  // Frame 1, side 200 -> 10, 20, 30 px: errors (along y) 25 and four points beyond 30.
  const double err1[J] = {25, 31, 40, 50, 60};
  for (int64_t j = 0; j < J; ++j) pred.uv[2 * (J + j) + 1] -= err1[j];
  const hm::TrackMetrics m = hm::evaluate_track(tr, tr, {}, &pred, &gt);
  ASSERT_EQ(m.clips.size(), 1u);
  EXPECT_TRUE(m.has_pck);
  EXPECT_DOUBLE_EQ(value(m.clips[0], "PCK@0.05"), 1.0 / 9);
  EXPECT_DOUBLE_EQ(value(m.clips[0], "PCK@0.1"), 2.0 / 9);
  EXPECT_DOUBLE_EQ(value(m.clips[0], "PCK@0.15"), 4.0 / 9);
  const hm::Summary s = hm::summarize({&m}, 1000.0);
  EXPECT_DOUBLE_EQ(*s.means.at("PCK@0.15"), 4.0 / 9);  // a fraction, not scaled by the units
}

TEST(TrajectoryMetrics, OverallIsTheMeanOverAllClipsOfAllTracks) {
  const hm::Trajectory gt1 = random_trajectory(120, 121), gt2 = random_trajectory(30, 123);
  const hm::TrackMetrics a = hm::evaluate_track(random_trajectory(120, 122), gt1, {});
  const hm::TrackMetrics b = hm::evaluate_track(random_trajectory(30, 124), gt2, {});
  ASSERT_EQ(a.clips.size(), 2u);
  ASSERT_EQ(b.clips.size(), 1u);
  const hm::Summary s = hm::summarize({&a, &b}, 100.0);
  EXPECT_EQ(s.clips, 3);
  const double expected =
      100.0 * (value(a.clips[0], hm::kFa) + value(a.clips[1], hm::kFa) + value(b.clips[0], hm::kFa)) / 3;
  EXPECT_NEAR(*s.means.at(hm::kFa), expected, 1e-12 * expected);
  EXPECT_EQ(s.means.count("PCK@0.05"), 0u);
}

TEST(TrajectoryMetrics, RejectsMismatchedSizes) {
  const hm::Trajectory a = random_trajectory(10, 131), b = random_trajectory(11, 132);
  EXPECT_THROW(hm::evaluate_track(a, b, {}), std::invalid_argument);
  hm::Trajectory c = a;
  c.valid.assign(3, 1);
  EXPECT_THROW(hm::evaluate_track(c, a, {}), std::invalid_argument);
}
