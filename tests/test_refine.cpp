// `haptic refine`'s pieces (issue 6.2): the templated MANO joints against ref::ManoRef, the
// objective's automatic derivatives against finite differences, the refinement of a synthetic
// sequence with known truth (both solvers, a right and a mirrored left hand), and the
// keypoints file's errors.
#include "host/refine/keypoints_file.h"
#include "host/refine/mano_autodiff.h"
#include "host/refine/refine_objective.h"
#include "host/refine/run_tracks.h"
#include "host/refine/solvers.h"
#include "host/trajectory.h"
#include "model/io/array.h"
#include "model/mano/mano_model.h"
#include "model/mano/synthetic_hand.h"
#include "model/ref/mano_ref.h"
#include "tests/testutil.h"

#include <ceres/rotation.h>

#include <cmath>
#include <cstdio>
#include <random>

namespace {

using namespace haptic;
using namespace haptic::refine;

const ManoModel& hand() {
  static const ManoModel m = mano_from_arrays(make_synthetic_hand(3), "mano.", "synthetic hand");
  return m;
}
const ref::ManoRef& mano() {
  static const ref::ManoRef r(hand());
  return r;
}

void aa_to_matrix(const double* aa, float* R) {
  double M[9];
  ceres::AngleAxisToRotationMatrix(aa, ceres::RowMajorAdapter3x3(M));
  for (int e = 0; e < 9; ++e) R[e] = float(M[e]);
}

// R1 · R2 (3x3 row-major).
void compose(const float* A, const float* B, float* C) {
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) C[r * 3 + c] = A[r * 3] * B[c] + A[r * 3 + 1] * B[3 + c] + A[r * 3 + 2] * B[6 + c];
}

TEST(ManoAutodiff, JointsMatchManoRef) {
  const int N = 5;
  std::mt19937 rng(11);
  std::normal_distribution<double> g(0.0, 0.5);
  std::vector<float> R(size_t(N) * 16 * 9), betas(size_t(N) * 10);
  for (auto& b : betas) b = float(g(rng));
  for (int i = 0; i < N * 16; ++i) {
    const double aa[3] = {g(rng), g(rng), g(rng)};
    aa_to_matrix(aa, &R[size_t(i) * 9]);
  }
  const ref::ManoOutput o = mano().forward(R.data(), betas.data(), N);
  double err = 0, amax = 0;
  for (int n = 0; n < N; ++n) {
    const ManoJointsBasis b = make_joints_basis(mano(), &betas[size_t(n) * 10]);
    std::vector<double> Rd(R.begin() + n * 144, R.begin() + (n + 1) * 144), X(size_t(b.K) * 3);
    mano_joints(b, Rd.data(), X.data());
    for (size_t i = 0; i < X.size(); ++i) {
      err = std::max(err, std::abs(X[i] - o.joints[size_t(n) * b.K * 3 + i]));
      amax = std::max(amax, std::abs(X[i]));
    }
  }
  std::printf("templated joints vs ManoRef: max err %.3e m (max |x| %.3f m)\n", err, amax);
  EXPECT_LT(err, 2e-6);
}

// A synthetic sequence: the truth moves smoothly, the prediction is the truth with per-frame
// jitter and a constant offset; keypoints are the truth's exact projections.
struct Sequence {
  int T = 24;
  Intrinsics intr{600.f, 600.f, 320.f, 240.f};
  std::vector<float> betas;
  std::vector<float> R_true, R_pred;  // (T, 16, 9)
  std::vector<float> t_true, t_pred;  // (T, 3) network frame
};

Sequence make_sequence(uint64_t seed) {
  Sequence s;
  const int T = s.T;
  std::mt19937 rng{uint32_t(seed)};
  std::normal_distribution<double> g(0.0, 1.0);
  s.betas.resize(10);
  for (auto& b : s.betas) b = float(0.5 * g(rng));
  s.R_true.resize(size_t(T) * 144);
  s.R_pred.resize(size_t(T) * 144);
  s.t_true.resize(size_t(T) * 3);
  s.t_pred.resize(size_t(T) * 3);
  const double offset_aa[3] = {0.06, -0.04, 0.03};
  float offset_R[9];
  aa_to_matrix(offset_aa, offset_R);
  for (int t = 0; t < T; ++t) {
    const double u = double(t) / (T - 1);
    for (int j = 0; j < 16; ++j) {
      double aa[3];
      if (j == 0) {
        aa[0] = 0.2 * std::sin(M_PI * u);
        aa[1] = 0.3 * u - 0.15;
        aa[2] = 0.1 * std::cos(M_PI * u);
      } else {
        aa[0] = 0.1 * std::sin(M_PI * u + 0.3 * j);
        aa[1] = 0.15 * std::cos(M_PI * u + 0.2 * j);
        aa[2] = 0.3 + 0.2 * std::sin(2 * M_PI * u + 0.1 * j);
      }
      float* Rt = &s.R_true[(size_t(t) * 16 + j) * 9];
      aa_to_matrix(aa, Rt);
      const double sd = j == 0 ? 0.02 : 0.04;
      const double jit[3] = {sd * g(rng), sd * g(rng), sd * g(rng)};
      float J[9], tmp[9];
      aa_to_matrix(jit, J);
      compose(Rt, J, tmp);
      if (j == 0) compose(offset_R, tmp, &s.R_pred[(size_t(t) * 16) * 9]);
      else std::copy_n(tmp, 9, &s.R_pred[(size_t(t) * 16 + j) * 9]);
    }
    const double tt[3] = {0.06 * std::sin(M_PI * u) - 0.03, -0.02 + 0.04 * u, 0.55 + 0.05 * u};
    const double off[3] = {0.012, -0.009, 0.02};
    for (int c = 0; c < 3; ++c) {
      s.t_true[size_t(t) * 3 + c] = float(tt[c]);
      s.t_pred[size_t(t) * 3 + c] = float(tt[c] + off[c] + 0.004 * g(rng));
    }
  }
  return s;
}

// What `haptic run` would write for these network-frame poses.
TrackResult make_track(const Sequence& s, const std::vector<float>& R, const std::vector<float>& tn, bool left) {
  const ManoModel& m = hand();
  const int T = s.T, V = m.V, K = m.num_out_joints();
  std::vector<float> betas;
  for (int t = 0; t < T; ++t) betas.insert(betas.end(), s.betas.begin(), s.betas.end());
  const ref::ManoOutput o = mano().forward(R.data(), betas.data(), T);
  TrackResult r;
  r.id = left ? "left" : "right";
  r.left = left;
  r.frames = T;
  r.V = V;
  r.K = K;
  r.intr = s.intr;
  r.valid.assign(size_t(T), 1);
  r.interpolated.assign(size_t(T), 0);
  r.boxes.assign(size_t(T) * 4, 0.f);
  r.betas = betas;
  r.pred_cam.assign(size_t(T) * 3, 0.f);
  r.depth.resize(size_t(T));
  r.transl.resize(size_t(T) * 3);
  r.joints.resize(size_t(T) * K * 3);
  r.vertices.resize(size_t(T) * V * 3);
  r.keypoints_2d.resize(size_t(T) * K * 2);
  r.faces.assign(m.faces.begin(), m.faces.end());
  for (int t = 0; t < T; ++t) {
    r.global_orient.insert(r.global_orient.end(), R.begin() + t * 144, R.begin() + t * 144 + 9);
    r.hand_pose.insert(r.hand_pose.end(), R.begin() + t * 144 + 9, R.begin() + (t + 1) * 144);
    const Vec3 t3 = {tn[size_t(t) * 3], tn[size_t(t) * 3 + 1], tn[size_t(t) * 3 + 2]};
    const float zero[3] = {0, 0, 0};
    to_camera(zero, 1, t3, left, &r.transl[size_t(t) * 3]);
    r.depth[size_t(t)] = t3[2];
    to_camera(&o.vertices[size_t(t) * V * 3], size_t(V), t3, left, &r.vertices[size_t(t) * V * 3]);
    to_camera(&o.joints[size_t(t) * K * 3], size_t(K), t3, left, &r.joints[size_t(t) * K * 3]);
    project(&r.joints[size_t(t) * K * 3], size_t(K), s.intr, &r.keypoints_2d[size_t(t) * K * 2]);
  }
  return r;
}

// The truth's keypoints (confidence 1), none in frames [gap0, gap1).
TrackKeypoints keypoints_of(const TrackResult& truth, int gap0, int gap1) {
  TrackKeypoints k;
  k.frames = truth.frames;
  k.K = truth.K;
  k.xyc.assign(size_t(k.frames) * k.K * 3, 0.f);
  k.present.assign(size_t(k.frames), 0);
  for (int t = 0; t < k.frames; ++t) {
    if (t >= gap0 && t < gap1) continue;
    k.present[size_t(t)] = 1;
    for (int j = 0; j < k.K; ++j) {
      k.xyc[(size_t(t) * k.K + j) * 3] = truth.keypoints_2d[(size_t(t) * k.K + j) * 2];
      k.xyc[(size_t(t) * k.K + j) * 3 + 1] = truth.keypoints_2d[(size_t(t) * k.K + j) * 2 + 1];
      k.xyc[(size_t(t) * k.K + j) * 3 + 2] = 1.f;
    }
  }
  return k;
}

// Mean |a_pred - a_true| over joints and interior frames, mm per frame².
double accel_error_mm(const TrackResult& p, const TrackResult& g) {
  double sum = 0;
  int n = 0;
  const int K = p.K;
  for (int t = 1; t + 1 < p.frames; ++t)
    for (int k = 0; k < K; ++k) {
      double d2 = 0;
      for (int c = 0; c < 3; ++c) {
        auto a = [&](const TrackResult& r) {
          return double(r.joints[(size_t(t - 1) * K + k) * 3 + c]) - 2.0 * r.joints[(size_t(t) * K + k) * 3 + c] +
                 r.joints[(size_t(t + 1) * K + k) * 3 + c];
        };
        const double d = a(p) - a(g);
        d2 += d * d;
      }
      sum += std::sqrt(d2);
      ++n;
    }
  return 1000 * sum / n;
}

// Mean joint distance between two tracks over frames [t0, t1), mm.
double joint_distance_mm(const TrackResult& a, const TrackResult& b, int t0, int t1) {
  double sum = 0;
  int n = 0;
  for (int t = t0; t < t1; ++t)
    for (int k = 0; k < a.K; ++k) {
      double d2 = 0;
      for (int c = 0; c < 3; ++c) {
        const double d = double(a.joints[(size_t(t) * a.K + k) * 3 + c]) - b.joints[(size_t(t) * a.K + k) * 3 + c];
        d2 += d * d;
      }
      sum += std::sqrt(d2);
      ++n;
    }
  return 1000 * sum / n;
}

struct Refined {
  TrackResult track;
  SolveReport report;
};

Refined run_refine(const TrackResult& pred, const TrackKeypoints& kp, SolverKind solver, int iterations = 0) {
  const TrackInput in = track_input(pred, &kp, 0.3, BetasMode::TrackMean);
  TrackObjective obj(mano(), in);
  SolveOptions so;
  so.solver = solver;
  so.iterations = iterations;
  Refined r;
  r.report = solve(obj, so);
  r.track = refined_track(pred, in, obj, mano());
  // The objective's joints (templated MANO, double) and the written ones (ManoRef, float) agree.
  const std::vector<double> X = obj.camera_joints();
  double err = 0;
  for (size_t i = 0; i < X.size(); ++i) err = std::max(err, std::abs(X[i] - r.track.joints[i]));
  EXPECT_LT(err, 5e-6) << "objective joints vs written joints";
  return r;
}

TEST(RefineObjective, GradientMatchesFiniteDifferences) {
  const Sequence s = make_sequence(5);
  const TrackResult truth = make_track(s, s.R_true, s.t_true, false);
  const TrackResult pred = make_track(s, s.R_pred, s.t_pred, true);  // left: the mirror path too
  TrackKeypoints kp = keypoints_of(make_track(s, s.R_true, s.t_true, true), 3, 5);
  TrackObjective obj(mano(), track_input(pred, &kp, 0.3, BetasMode::TrackMean));
  std::mt19937 rng(2);
  std::uniform_real_distribution<double> u(-0.05, 0.05);
  for (double& p : obj.parameters()) p = u(rng);  // away from the prior, where terms are not flat
  ceres::Problem::EvaluateOptions eo;
  eo.parameter_blocks = obj.blocks();
  double cost = 0;
  std::vector<double> grad;
  ASSERT_TRUE(obj.problem().Evaluate(eo, &cost, nullptr, &grad, nullptr));
  ASSERT_EQ(int(grad.size()), obj.parameter_count());
  const TermValues tv = obj.evaluate();
  EXPECT_NEAR(cost, tv.total, 1e-12 * std::max(1.0, cost)) << "the terms add up to Ceres' cost";
  // Block order is (rotations, translation) per frame, in memory order.
  double worst = 0;
  for (int trial = 0; trial < 40; ++trial) {
    const int i = int(rng() % uint32_t(grad.size()));
    double& p = obj.parameters()[size_t(i)];
    const double h = 1e-6, p0 = p;
    p = p0 + h;
    const double cp = obj.evaluate().total;
    p = p0 - h;
    const double cm = obj.evaluate().total;
    p = p0;
    const double fd = (cp - cm) / (2 * h);
    const double rel = std::abs(fd - grad[size_t(i)]) / std::max(1e-6, std::abs(fd) + std::abs(grad[size_t(i)]));
    worst = std::max(worst, rel);
    EXPECT_LT(rel, 1e-4) << "parameter " << i << ": autodiff " << grad[size_t(i)] << ", finite difference " << fd;
  }
  std::printf("gradient vs central differences: worst relative error %.2e over 40 parameters\n", worst);
}

TEST(Refine, SyntheticSequenceBothSolvers) {
  const Sequence s = make_sequence(1);
  const TrackResult truth = make_track(s, s.R_true, s.t_true, false);
  const TrackResult pred = make_track(s, s.R_pred, s.t_pred, false);
  const int gap0 = 10, gap1 = 14;
  const TrackKeypoints kp = keypoints_of(truth, gap0, gap1);

  const TrackStats before = track_stats(pred, &kp, 0.3);
  const double acc_err0 = accel_error_mm(pred, truth);
  std::printf("%-6s %6s %9s %12s %12s %9s %9s %11s %9s\n", "solver", "iters", "seconds", "loss0", "loss", "2D px",
              "acc mm", "acc err mm", "gap mm");
  std::printf("%-6s %6s %9s %12s %12s %9.3f %9.3f %11.3f %9s\n", "pred", "-", "-", "-", "-", before.keypoint_error_px,
              before.accel_3d_mm, acc_err0, "-");
  double final_loss[2] = {0, 0};
  for (SolverKind solver : {SolverKind::Ceres, SolverKind::AdamW}) {
    const Refined r = run_refine(pred, kp, solver);
    const TrackStats after = track_stats(r.track, &kp, 0.3);
    const double acc_err = accel_error_mm(r.track, truth);
    const double gap_move = joint_distance_mm(r.track, pred, gap0, gap1);
    const double seen_move = joint_distance_mm(r.track, pred, 0, gap0);
    std::printf("%-6s %6d %9.3f %12.5e %12.5e %9.3f %9.3f %11.3f %9.3f  (frames with keypoints moved %.3f mm)\n",
                r.report.solver.c_str(), r.report.iterations, r.report.seconds, r.report.initial.total,
                r.report.final.total, after.keypoint_error_px, after.accel_3d_mm, acc_err, gap_move, seen_move);
    final_loss[solver == SolverKind::Ceres ? 0 : 1] = r.report.final.total;
    EXPECT_LT(r.report.final.total, r.report.initial.total);
    EXPECT_LT(after.keypoint_error_px, 0.7 * before.keypoint_error_px) << r.report.solver;
    EXPECT_LT(after.accel_3d_mm, 0.6 * before.accel_3d_mm) << r.report.solver;
    EXPECT_LT(acc_err, 0.6 * acc_err0) << r.report.solver;
    // Frames without keypoints only follow their neighbours' smoothing: they stay near the
    // prediction, closer than the frames that the keypoints pull.
    EXPECT_LT(gap_move, seen_move) << r.report.solver;
    EXPECT_LT(gap_move, 8.0) << r.report.solver;
  }
  EXPECT_LE(final_loss[0], final_loss[1]) << "Ceres ends no higher than the AdamW baseline";
}

TEST(Refine, LeftHandIsTheMirrorOfTheRight) {
  const Sequence s = make_sequence(2);
  const TrackResult pred_r = make_track(s, s.R_pred, s.t_pred, false);
  const TrackResult pred_l = make_track(s, s.R_pred, s.t_pred, true);
  const TrackKeypoints kp_r = keypoints_of(make_track(s, s.R_true, s.t_true, false), 0, 0);
  const TrackKeypoints kp_l = keypoints_of(make_track(s, s.R_true, s.t_true, true), 0, 0);
  const Refined r = run_refine(pred_r, kp_r, SolverKind::Ceres);
  const Refined l = run_refine(pred_l, kp_l, SolverKind::Ceres);
  EXPECT_NEAR(r.report.initial.total, l.report.initial.total, 1e-9 * r.report.initial.total);
  EXPECT_NEAR(r.report.final.total, l.report.final.total, 1e-6 * r.report.initial.total);
  double err = 0;
  for (size_t i = 0; i < r.track.joints.size(); ++i) {
    const double sign = i % 3 == 0 ? -1.0 : 1.0;
    err = std::max(err, std::abs(double(l.track.joints[i]) - sign * r.track.joints[i]));
  }
  EXPECT_LT(err, 1e-5) << "the left hand's refined joints are the mirrored right hand's";
  EXPECT_LT(track_stats(l.track, &kp_l, 0.3).keypoint_error_px, 0.7 * track_stats(pred_l, &kp_l, 0.3).keypoint_error_px);
  // Left hands keep the network's rotations: the same as the right hand's.
  for (size_t i = 0; i < r.track.global_orient.size(); ++i)
    ASSERT_NEAR(l.track.global_orient[i], r.track.global_orient[i], 1e-4);
}

TEST(Refine, LowConfidencePointsAreIgnored) {
  const Sequence s = make_sequence(3);
  const TrackResult truth = make_track(s, s.R_true, s.t_true, false);
  const TrackResult pred = make_track(s, s.R_pred, s.t_pred, false);
  TrackKeypoints clean = keypoints_of(truth, 0, 0);
  TrackKeypoints noisy = clean;
  for (int t = 0; t < s.T; t += 3)
    for (int k = 0; k < clean.K; k += 2) {
      clean.xyc[(size_t(t) * clean.K + k) * 3 + 2] = 0.f;
      float* p = &noisy.xyc[(size_t(t) * noisy.K + k) * 3];
      p[0] += 300.f;
      p[1] -= 200.f;
      p[2] = 0.29f;
    }
  const Refined a = run_refine(pred, clean, SolverKind::Ceres);
  const Refined b = run_refine(pred, noisy, SolverKind::Ceres);
  EXPECT_EQ(a.report.final.total, b.report.final.total);
  EXPECT_EQ(a.track.joints, b.track.joints);
}

TEST(Refine, NoKeypointsOnlySmoothsNearThePrior) {
  const Sequence s = make_sequence(4);
  const TrackResult pred = make_track(s, s.R_pred, s.t_pred, false);
  const TrackInput in = track_input(pred, nullptr, 0.3, BetasMode::PerFrame);
  TrackObjective obj(mano(), in);
  EXPECT_EQ(obj.observed_points(), 0);
  const SolveReport r = solve(obj, {});
  EXPECT_EQ(r.initial.reprojection, 0.0);
  EXPECT_EQ(r.initial.prior, 0.0);
  EXPECT_LT(r.final.total, r.initial.total);
  const TrackResult out = refined_track(pred, in, obj, mano());
  EXPECT_LT(track_stats(out, nullptr, 0.3).accel_3d_mm, track_stats(pred, nullptr, 0.3).accel_3d_mm);
  // Smoothing takes out the jitter (a few mm) and leaves the offset: the frames move by about
  // the jitter, far less than the prediction's distance to the truth.
  const TrackResult truth = make_track(s, s.R_true, s.t_true, false);
  const double moved = joint_distance_mm(out, pred, 0, s.T), off = joint_distance_mm(pred, truth, 0, s.T);
  std::printf("no keypoints: joints moved %.3f mm on average; the prediction is %.3f mm from the truth\n", moved, off);
  EXPECT_LT(moved, 10.0);
  EXPECT_LT(moved, 0.4 * off);
}

TEST(Refine, InvalidFramesAreLeftAlone) {
  const Sequence s = make_sequence(6);
  TrackResult pred = make_track(s, s.R_pred, s.t_pred, false);
  const TrackKeypoints kp = keypoints_of(make_track(s, s.R_true, s.t_true, false), 0, 0);
  pred.valid[7] = 0;
  pred.transl[7 * 3 + 2] = -5.f;  // a placeholder that would be behind the camera
  const TrackInput in = track_input(pred, &kp, 0.3, BetasMode::TrackMean);
  TrackObjective obj(mano(), in);
  EXPECT_EQ(obj.valid_frames(), s.T - 1);
  solve(obj, {});
  const TrackResult out = refined_track(pred, in, obj, mano());
  for (int k = 0; k < pred.K * 3; ++k) ASSERT_EQ(out.joints[7 * pred.K * 3 + k], pred.joints[7 * pred.K * 3 + k]);
  ASSERT_EQ(out.transl[7 * 3 + 2], -5.f);
}

// --- keypoints file ---------------------------------------------------------------------------

std::string points(int n, const std::string& p = "[1, 2, 0.9]") {
  std::string s = "[";
  for (int i = 0; i < n; ++i) s += (i ? ", " : "") + p;
  return s + "]";
}

void expect_error(const std::string& text, std::vector<std::string> parts) {
  try {
    parse_keypoints_json(text, "kp.json", 21);
    ADD_FAILURE() << "no error for: " << text.substr(0, 120);
  } catch (const InputError& e) {
    const std::string msg = e.what();
    EXPECT_EQ(msg.rfind("kp.json: ", 0), 0u) << msg;
    for (const auto& p : parts) EXPECT_NE(msg.find(p), std::string::npos) << "'" << p << "' not in: " << msg;
  }
}

TEST(KeypointsFile, Parses) {
  const std::string text = "{\"tracks\": {\"right\": [null, " + points(21) + ", " +
                           points(21, "null").replace(1, 4, "[5, 6, 0.1]") + "]}}";
  const KeypointsFile f = parse_keypoints_json(text, "kp.json", 21);
  ASSERT_EQ(f.tracks.size(), 1u);
  const TrackKeypoints& t = f.tracks.at("right");
  EXPECT_EQ(t.frames, 3);
  EXPECT_EQ(t.present, (std::vector<uint8_t>{0, 1, 1}));
  EXPECT_EQ(t.xyc[(21 + 4) * 3], 1.f);
  EXPECT_EQ(t.xyc[(21 + 4) * 3 + 2], 0.9f);
  EXPECT_EQ(t.xyc[(42) * 3 + 1], 6.f);
  EXPECT_EQ(t.xyc[(43) * 3 + 2], 0.f) << "a null point has confidence 0";
  EXPECT_NO_THROW(check_keypoints_against_run(f, {{"right", 3}, {"left", 9}}, "kp.json"));
}

TEST(KeypointsFile, Errors) {
  expect_error("{\"tracks\": {", {"malformed JSON", "line 1"});
  expect_error("[1, 2]", {"expected an object {\"tracks\""});
  expect_error("{\"frames\": []}", {"without 'tracks'"});
  expect_error("{\"tracks\": [1]}", {"tracks: expected an object"});
  expect_error("{\"tracks\": {\"a\": 3}}", {"tracks.\"a\"", "one entry"});
  expect_error("{\"tracks\": {\"a\": [null, " + points(20) + "]}}", {"tracks.\"a\" frame 1", "21 points", "a list of 20"});
  expect_error("{\"tracks\": {\"a\": [" + points(21, "[1, 2]") + "]}}", {"tracks.\"a\" frame 0 point 0", "3 numbers"});
  expect_error("{\"tracks\": {\"a\": [" + points(21).replace(1, 11, "[1, \"x\", 1]") + "]}}",
               {"frame 0 point 0", "as numbers", "string"});
  const KeypointsFile f = parse_keypoints_json("{\"tracks\": {\"a\": [null, null], \"rihgt\": [null]}}", "kp.json", 21);
  try {
    check_keypoints_against_run(f, {{"a", 2}, {"right", 1}}, "kp.json");
    ADD_FAILURE() << "unknown track accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("tracks.\"rihgt\": the run has no such track (it has: a, right)"), std::string::npos)
        << e.what();
  }
  try {
    check_keypoints_against_run(f, {{"a", 3}, {"rihgt", 1}}, "kp.json");
    ADD_FAILURE() << "frame count mismatch accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("kp.json: tracks.\"a\": 2 frames, but the run's track has 3"), std::string::npos)
        << e.what();
  }
}

}  // namespace
