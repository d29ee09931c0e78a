#pragma once
// The objective of `haptic refine` for one track (the paper's test-time optimisation), as a
// Ceres problem with automatic differentiation through MANO. The exact objective, with every
// length in metres:
//
//   E = 10 · mean_{(t,k) observed} |(n(X_tk) - n_tk) · Z_t|²                 reprojection
//     +  1 · mean_{t,k} |X_{t-1,k} - 2 X_tk + X_{t+1,k}|²                   3D acceleration
//     +  1 · mean_{t,k} |(n(X_{t-1,k}) - 2 n(X_tk) + n(X_{t+1,k})) · Z_t|²    2D acceleration
//     + 10 · mean_t ( |τ_t - τ⁰_t|² + ℓ² · mean_j |δ_tj|² )                 distance to the prior
//
// X_tk: camera-space joint k of frame t (metres), MANO(R_t, β) + τ_t, x mirrored for a left
// hand; n(X) = (X/Z, Y/Z) and n_tk = ((u - c_x)/f, (v - c_y)/f) the observed keypoint with
// f = f_x for both axes (SPEC §4), so n · Z_t is the 2D error as a length in the plane of the
// hand, Z_t the mean depth of frame t's prior joints (a constant). "Observed": confidence at
// least the threshold. Accelerations over every three consecutive valid frames.
// Parameters per valid frame: δ_tj (j = 0..15) axis-angle offsets with R_tj = R⁰_tj · Exp(δ_tj),
// so δ = 0 is the prediction and |δ| its geodesic angle, and the translation τ_t. The rotation
// part of the prior is a length too: ℓ (the mean bone length of the rest skeleton) times the
// angle, about how far the rotation moves the next joint. Betas are fixed.
// The parameters are in the network's frame: a left hand keeps the network's right-hand
// rotations (what `haptic run` stores) and only its camera-space points are mirrored.
#include "host/boxes_file.h"
#include "host/refine/mano_autodiff.h"

#include <ceres/ceres.h>

#include <memory>
#include <vector>

namespace haptic::refine {

struct Weights {
  double reprojection = 10, accel_3d = 1, accel_2d = 1, prior = 10;
};

struct TrackInput {
  int frames = 0;
  bool left = false;
  Intrinsics intr;
  std::vector<uint8_t> valid;     // (T) frames with a prediction; others are left alone
  std::vector<double> rotations;  // (T, J, 9) row-major, the prior (network frame)
  std::vector<double> transl;     // (T, 3) the prior translation (network frame)
  std::vector<float> betas;       // (T, nb), fixed
  std::vector<float> keypoints;   // (T, K, 3) x, y, confidence in pixels; empty: none at all
  double confidence = 0.3;
};

struct TermValues {
  double reprojection = 0, accel_3d = 0, accel_2d = 0, prior = 0, total = 0;
};

// Parameters per frame: 3 J rotation offsets then 3 translation.
constexpr int kJoints = 16;
constexpr int kFrameParams = 3 * kJoints + 3;

class TrackObjective {
 public:
  // Throws InputError if the hand model does not have MANO's 16 joints or a valid frame's
  // prior lies behind the camera.
  TrackObjective(const ref::ManoRef& mano, const TrackInput& in, const Weights& w = {});
  ~TrackObjective();
  TrackObjective(const TrackObjective&) = delete;
  TrackObjective& operator=(const TrackObjective&) = delete;

  // Its residuals read joints that its evaluation callback computes once per point for all
  // frames, so its cost is exactly E (Ceres' ½ Σ r² with the weights folded into r).
  ceres::Problem& problem();
  // The parameter blocks (two per valid frame: rotations, translation) in problem order, and
  // their storage: kFrameParams per frame of the track, the prior at construction.
  const std::vector<double*>& blocks() const;
  std::vector<double>& parameters();
  int parameter_count() const;  // over valid frames

  TermValues evaluate();  // each term as weighted in E, at the current parameters
  int observed_points() const { return observed_; }
  int valid_frames() const;

  // At the current parameters: rotations (T, J, 9) and translations (T, 3) in the network's
  // frame, and camera-space joints (T, K, 3); invalid frames keep the prior.
  void pose(std::vector<float>& rotations, std::vector<float>& transl) const;
  std::vector<double> camera_joints() const;

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
  int observed_ = 0;
};

}  // namespace haptic::refine
