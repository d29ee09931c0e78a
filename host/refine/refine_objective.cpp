#include "host/refine/refine_objective.h"

#include "model/io/array.h"

#include <ceres/jet.h>
#include <ceres/rotation.h>

#include <cmath>
#include <string>

namespace haptic::refine {

namespace {

using Jet = ceres::Jet<double, kFrameParams>;
constexpr int kRot = 3 * kJoints;

struct FrameConst {
  int basis = 0;
  double R0[kJoints * 9] = {};
  double t0[3] = {};
  double depth = 1;  // Z_t: mean depth of the prior's joints
};

// Camera-space joints (K, 3) of one frame for its parameters p (kFrameParams).
template <class T>
void camera_joints_of(const FrameConst& fc, const ManoJointsBasis& b, bool left, const T* p, T* X) {
  std::vector<T> R(size_t(kJoints) * 9);
  for (int j = 0; j < kJoints; ++j) {
    T E[9];
    ceres::AngleAxisToRotationMatrix(p + 3 * j, ceres::RowMajorAdapter3x3(E));
    const double* A = fc.R0 + 9 * j;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c)
        R[size_t(j) * 9 + r * 3 + c] = A[r * 3] * E[c] + A[r * 3 + 1] * E[3 + c] + A[r * 3 + 2] * E[6 + c];
  }
  mano_joints(b, R.data(), X);
  for (int k = 0; k < b.K; ++k) {
    for (int c = 0; c < 3; ++c) X[k * 3 + c] += fc.t0[c] + p[kRot + c];
    if (left) X[k * 3] = -X[k * 3];
  }
}

// Points nearer than this (metres) make a step invalid: projection is undefined behind the camera.
constexpr double kMinDepth = 1e-3;

// Writes residual `row` and its derivative with respect to one frame's two parameter blocks,
// scaled by `coef` (accelerations combine several frames' Jets).
void put(const Jet& r, int row, double coef, double* residual_or_null, double** jac, int rot_block) {
  if (residual_or_null) residual_or_null[row] += coef * r.a;
  if (!jac) return;
  if (jac[rot_block])
    for (int i = 0; i < kRot; ++i) jac[rot_block][size_t(row) * kRot + i] = coef * r.v[i];
  if (jac[rot_block + 1])
    for (int i = 0; i < 3; ++i) jac[rot_block + 1][size_t(row) * 3 + i] = coef * r.v[kRot + i];
}

}  // namespace

struct TrackObjective::Impl {
  struct Cache : ceres::EvaluationCallback {
    Impl* o = nullptr;
    void PrepareForEvaluation(bool, bool new_point) override {
      // Jets are always computed: a plain evaluation is followed by the Jacobian at the same
      // point whenever a step is accepted, so doing both at once is cheaper overall.
      if (new_point || !o->ready) o->compute();
    }
  };

  TrackInput in;
  Weights w;
  int K = 0;
  std::vector<ManoJointsBasis> bases;
  std::vector<FrameConst> fc;
  std::vector<double> params;
  std::vector<double*> blocks;
  std::vector<Jet> X;  // (T, K, 3) at the current point
  bool ready = false;
  Cache cache;
  std::unique_ptr<ceres::Problem> problem;
  std::vector<ceres::ResidualBlockId> ids[4];  // reprojection, accel 3D, accel 2D, prior

  bool valid(int t) const { return in.valid[size_t(t)] != 0; }

  void compute() {
    const int T = in.frames;
#pragma omp parallel for schedule(dynamic)
    for (int t = 0; t < T; ++t) {
      if (!valid(t)) continue;
      Jet p[kFrameParams];
      for (int i = 0; i < kFrameParams; ++i) p[i] = Jet(params[size_t(t) * kFrameParams + i], i);
      camera_joints_of(fc[size_t(t)], bases[size_t(fc[size_t(t)].basis)], in.left, p, &X[size_t(t) * K * 3]);
    }
    ready = true;
  }

  const Jet* joints(int t) const { return &X[size_t(t) * K * 3]; }
};

namespace {

using Impl = TrackObjective::Impl;

class ReprojectionCost : public ceres::CostFunction {
 public:
  ReprojectionCost(const Impl* o, int t, std::vector<int> points, std::vector<double> target, double scale)
      : o_(o), t_(t), points_(std::move(points)), target_(std::move(target)), scale_(scale) {
    set_num_residuals(int(points_.size()) * 2);
    mutable_parameter_block_sizes()->assign({kRot, 3});
  }
  bool Evaluate(double const* const*, double* residuals, double** jac) const override {
    const Jet* X = o_->joints(t_);
    std::fill(residuals, residuals + num_residuals(), 0.0);
    for (size_t i = 0; i < points_.size(); ++i) {
      const Jet* x = X + points_[i] * 3;
      if (x[2].a < kMinDepth) return false;
      put((x[0] / x[2] - target_[2 * i]) * scale_, int(2 * i), 1.0, residuals, jac, 0);
      put((x[1] / x[2] - target_[2 * i + 1]) * scale_, int(2 * i + 1), 1.0, residuals, jac, 0);
    }
    return true;
  }

 private:
  const Impl* o_;
  int t_;
  std::vector<int> points_;     // observed joints
  std::vector<double> target_;  // their normalised coordinates ((u - cx)/f, (v - cy)/f)
  double scale_;                // sqrt(2 w / N) · Z_t
};

// Second differences over frames t-1, t, t+1 of the 3D joints (dims 3) or of their normalised
// projections (dims 2).
class AccelerationCost : public ceres::CostFunction {
 public:
  AccelerationCost(const Impl* o, int t, int dims, double scale) : o_(o), t_(t), dims_(dims), scale_(scale) {
    set_num_residuals(o->K * dims);
    mutable_parameter_block_sizes()->assign({kRot, 3, kRot, 3, kRot, 3});
  }
  bool Evaluate(double const* const*, double* residuals, double** jac) const override {
    static constexpr double coef[3] = {1.0, -2.0, 1.0};
    std::fill(residuals, residuals + num_residuals(), 0.0);
    for (int m = 0; m < 3; ++m) {
      const Jet* X = o_->joints(t_ - 1 + m);
      for (int k = 0; k < o_->K; ++k) {
        const Jet* x = X + k * 3;
        if (dims_ == 3) {
          for (int c = 0; c < 3; ++c) put(x[c] * scale_, k * 3 + c, coef[m], residuals, jac, 2 * m);
        } else {
          if (x[2].a < kMinDepth) return false;
          put(x[0] / x[2] * scale_, k * 2, coef[m], residuals, jac, 2 * m);
          put(x[1] / x[2] * scale_, k * 2 + 1, coef[m], residuals, jac, 2 * m);
        }
      }
    }
    return true;
  }

 private:
  const Impl* o_;
  int t_, dims_;
  double scale_;
};

class PriorCost : public ceres::SizedCostFunction<kFrameParams, kRot, 3> {
 public:
  PriorCost(double rot_scale, double trans_scale) : rot_(rot_scale), trans_(trans_scale) {}
  bool Evaluate(double const* const* p, double* residuals, double** jac) const override {
    for (int i = 0; i < kRot; ++i) residuals[i] = rot_ * p[0][i];
    for (int i = 0; i < 3; ++i) residuals[kRot + i] = trans_ * p[1][i];
    if (jac && jac[0]) {
      std::fill(jac[0], jac[0] + kFrameParams * kRot, 0.0);
      for (int i = 0; i < kRot; ++i) jac[0][i * kRot + i] = rot_;
    }
    if (jac && jac[1]) {
      std::fill(jac[1], jac[1] + kFrameParams * 3, 0.0);
      for (int i = 0; i < 3; ++i) jac[1][(kRot + i) * 3 + i] = trans_;
    }
    return true;
  }

 private:
  double rot_, trans_;
};

}  // namespace

TrackObjective::TrackObjective(const ref::ManoRef& mano, const TrackInput& in, const Weights& w)
    : impl_(std::make_unique<Impl>()) {
  Impl& o = *impl_;
  const ManoModel& m = mano.model();
  if (m.J != kJoints)
    throw InputError(m.source + ": refine needs MANO's " + std::to_string(kJoints) + " joints, the hand model has " +
                     std::to_string(m.J));
  o.in = in;
  o.w = w;
  o.K = m.num_out_joints();
  const int T = in.frames, K = o.K, nb = m.nb;
  o.fc.resize(size_t(T));
  o.params.assign(size_t(T) * kFrameParams, 0.0);
  o.X.resize(size_t(T) * K * 3);
  o.cache.o = &o;

  // One basis per distinct shape (consecutive frames usually share one).
  std::vector<double> zero(kFrameParams, 0.0), Xd(size_t(K) * 3);
  for (int t = 0; t < T; ++t) {
    if (!o.valid(t)) continue;
    const float* bt = &in.betas[size_t(t) * nb];
    bool same = false;
    for (int u = t - 1; u >= 0; --u)
      if (o.valid(u)) {
        same = std::equal(bt, bt + nb, &in.betas[size_t(u) * nb]);
        if (same) o.fc[size_t(t)].basis = o.fc[size_t(u)].basis;
        break;
      }
    if (!same) {
      o.bases.push_back(make_joints_basis(mano, bt));
      o.fc[size_t(t)].basis = int(o.bases.size()) - 1;
    }
    FrameConst& f = o.fc[size_t(t)];
    std::copy_n(&in.rotations[size_t(t) * kJoints * 9], kJoints * 9, f.R0);
    std::copy_n(&in.transl[size_t(t) * 3], 3, f.t0);
    camera_joints_of(f, o.bases[size_t(f.basis)], in.left, zero.data(), Xd.data());
    double z = 0;
    for (int k = 0; k < K; ++k) {
      if (!(Xd[size_t(k) * 3 + 2] > kMinDepth))
        throw InputError("frame " + std::to_string(t) + ": the prediction's joint " + std::to_string(k) +
                         " lies at depth " + std::to_string(Xd[size_t(k) * 3 + 2]) +
                         " m, not in front of the camera (expected z > 0)");
      z += Xd[size_t(k) * 3 + 2];
    }
    f.depth = z / K;
  }

  ceres::Problem::Options po;
  po.evaluation_callback = &o.cache;
  o.problem = std::make_unique<ceres::Problem>(po);
  for (int t = 0; t < T; ++t) {
    if (!o.valid(t)) continue;
    double* p = &o.params[size_t(t) * kFrameParams];
    o.blocks.push_back(p);
    o.blocks.push_back(p + kRot);
    o.problem->AddParameterBlock(p, kRot);
    o.problem->AddParameterBlock(p + kRot, 3);
  }

  // Reprojection: one block per frame with observed points.
  const double f = in.intr.fx;
  std::vector<std::pair<int, std::vector<int>>> observed;
  if (!in.keypoints.empty())
    for (int t = 0; t < T; ++t) {
      if (!o.valid(t)) continue;
      std::vector<int> pts;
      for (int k = 0; k < K; ++k)
        if (in.keypoints[(size_t(t) * K + k) * 3 + 2] >= in.confidence) pts.push_back(k);
      observed_ += int(pts.size());
      if (!pts.empty()) observed.emplace_back(t, std::move(pts));
    }
  if (observed_ > 0 && w.reprojection > 0) {
    const double s = std::sqrt(2 * w.reprojection / observed_);
    for (auto& [t, pts] : observed) {
      std::vector<double> target;
      for (int k : pts) {
        const float* kp = &in.keypoints[(size_t(t) * K + k) * 3];
        target.push_back((double(kp[0]) - in.intr.cx) / f);
        target.push_back((double(kp[1]) - in.intr.cy) / f);
      }
      double* p = &o.params[size_t(t) * kFrameParams];
      o.ids[0].push_back(o.problem->AddResidualBlock(
          new ReprojectionCost(&o, t, pts, std::move(target), s * o.fc[size_t(t)].depth), nullptr, p, p + kRot));
    }
  }

  // Accelerations over each run of three valid frames.
  std::vector<int> mids;
  for (int t = 1; t + 1 < T; ++t)
    if (o.valid(t - 1) && o.valid(t) && o.valid(t + 1)) mids.push_back(t);
  if (!mids.empty()) {
    const double n = double(mids.size()) * K;
    for (int term = 1; term <= 2; ++term) {
      const double wt = term == 1 ? w.accel_3d : w.accel_2d;
      if (wt <= 0) continue;
      const double s = std::sqrt(2 * wt / n);
      for (int t : mids) {
        double* a = &o.params[size_t(t - 1) * kFrameParams];
        double* b = &o.params[size_t(t) * kFrameParams];
        double* c = &o.params[size_t(t + 1) * kFrameParams];
        const double scale = term == 1 ? s : s * o.fc[size_t(t)].depth;
        o.ids[term].push_back(o.problem->AddResidualBlock(new AccelerationCost(&o, t, term == 1 ? 3 : 2, scale),
                                                          nullptr, {a, a + kRot, b, b + kRot, c, c + kRot}));
      }
    }
  }

  // Distance to the prediction.
  const int nf = valid_frames();
  if (nf > 0 && w.prior > 0) {
    const double s = std::sqrt(2 * w.prior / nf);
    for (int t = 0; t < T; ++t) {
      if (!o.valid(t)) continue;
      const double len = o.bases[size_t(o.fc[size_t(t)].basis)].mean_bone_length;
      double* p = &o.params[size_t(t) * kFrameParams];
      o.ids[3].push_back(o.problem->AddResidualBlock(new PriorCost(s * len / std::sqrt(double(kJoints)), s),
                                                     nullptr, p, p + kRot));
    }
  }
}

TrackObjective::~TrackObjective() = default;

ceres::Problem& TrackObjective::problem() { return *impl_->problem; }
const std::vector<double*>& TrackObjective::blocks() const { return impl_->blocks; }
std::vector<double>& TrackObjective::parameters() { return impl_->params; }
int TrackObjective::parameter_count() const { return valid_frames() * kFrameParams; }

int TrackObjective::valid_frames() const {
  int n = 0;
  for (uint8_t v : impl_->in.valid) n += v != 0;
  return n;
}

TermValues TrackObjective::evaluate() {
  TermValues v;
  double* out[4] = {&v.reprojection, &v.accel_3d, &v.accel_2d, &v.prior};
  for (int m = 0; m < 4; ++m) {
    if (impl_->ids[m].empty()) continue;
    ceres::Problem::EvaluateOptions eo;
    eo.residual_blocks = impl_->ids[m];
    double cost = 0;
    if (!impl_->problem->Evaluate(eo, &cost, nullptr, nullptr, nullptr))
      throw std::runtime_error("refine: the objective cannot be evaluated at the current parameters");
    *out[m] = cost;
  }
  v.total = v.reprojection + v.accel_3d + v.accel_2d + v.prior;
  return v;
}

void TrackObjective::pose(std::vector<float>& rotations, std::vector<float>& transl) const {
  const Impl& o = *impl_;
  const int T = o.in.frames;
  rotations.assign(size_t(T) * kJoints * 9, 0.f);
  transl.assign(size_t(T) * 3, 0.f);
  for (int t = 0; t < T; ++t) {
    const double* p = &o.params[size_t(t) * kFrameParams];
    for (int j = 0; j < kJoints; ++j) {
      double E[9];
      ceres::AngleAxisToRotationMatrix(p + 3 * j, ceres::RowMajorAdapter3x3(E));
      const double* A = &o.in.rotations[(size_t(t) * kJoints + j) * 9];
      for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 3; ++c)
          rotations[(size_t(t) * kJoints + j) * 9 + r * 3 + c] =
              float(A[r * 3] * E[c] + A[r * 3 + 1] * E[3 + c] + A[r * 3 + 2] * E[6 + c]);
    }
    for (int c = 0; c < 3; ++c) transl[size_t(t) * 3 + c] = float(o.in.transl[size_t(t) * 3 + c] + p[kRot + c]);
  }
}

std::vector<double> TrackObjective::camera_joints() const {
  const Impl& o = *impl_;
  std::vector<double> X(size_t(o.in.frames) * o.K * 3, 0.0);
  for (int t = 0; t < o.in.frames; ++t)
    if (o.valid(t))
      camera_joints_of(o.fc[size_t(t)], o.bases[size_t(o.fc[size_t(t)].basis)], o.in.left,
                       &o.params[size_t(t) * kFrameParams], &X[size_t(t) * o.K * 3]);
  return X;
}

}  // namespace haptic::refine
