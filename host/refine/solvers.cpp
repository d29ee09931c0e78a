#include "host/refine/solvers.h"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <stdexcept>

namespace haptic::refine {

namespace {

double since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// Ceres' hook after each iteration, for progress.
class ProgressCallback : public ceres::IterationCallback {
 public:
  explicit ProgressCallback(const SolveOptions& o) : o_(o) {}
  ceres::CallbackReturnType operator()(const ceres::IterationSummary& s) override {
    if (o_.on_iteration && s.iteration > 0) o_.on_iteration(s.iteration, o_.iterations);
    return ceres::SOLVER_CONTINUE;
  }

 private:
  const SolveOptions& o_;
};

void solve_ceres(TrackObjective& obj, const SolveOptions& o, SolveReport& r) {
  ceres::Solver::Options so;
  so.minimizer_type = ceres::TRUST_REGION;
  so.trust_region_strategy_type = ceres::LEVENBERG_MARQUARDT;
  // Frames couple only through the three-frame accelerations: a banded normal matrix.
  if (ceres::IsSparseLinearAlgebraLibraryTypeAvailable(ceres::SUITE_SPARSE)) {
    so.linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY;
    so.sparse_linear_algebra_library_type = ceres::SUITE_SPARSE;
  } else if (ceres::IsSparseLinearAlgebraLibraryTypeAvailable(ceres::EIGEN_SPARSE)) {
    so.linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY;
    so.sparse_linear_algebra_library_type = ceres::EIGEN_SPARSE;
  } else {
    so.linear_solver_type = ceres::DENSE_QR;
  }
  so.max_num_iterations = o.iterations;
  so.function_tolerance = 1e-9;
  so.gradient_tolerance = 1e-14;
  so.parameter_tolerance = 1e-10;
  so.num_threads = o.threads;
  so.logging_type = o.verbose ? ceres::PER_MINIMIZER_ITERATION : ceres::SILENT;
  so.minimizer_progress_to_stdout = o.verbose;
  ProgressCallback progress(o);
  if (o.on_iteration) so.callbacks.push_back(&progress);
  ceres::Solver::Summary sum;
  const auto t0 = std::chrono::steady_clock::now();
  ceres::Solve(so, &obj.problem(), &sum);
  r.seconds = since(t0);
  r.iterations = int(sum.iterations.size()) - 1;  // the first entry is the initial point
  r.message = ceres::TerminationTypeToString(sum.termination_type) + std::string(": ") + sum.message;
  if (sum.termination_type == ceres::FAILURE) throw std::runtime_error("refine: Ceres failed: " + sum.message);
}

void solve_adamw(TrackObjective& obj, const SolveOptions& o, SolveReport& r) {
  ceres::Problem::EvaluateOptions eo;
  eo.parameter_blocks = obj.blocks();
  eo.num_threads = o.threads;
  const int n = obj.parameter_count();
  std::vector<double*> ptr;
  for (size_t b = 0; b < obj.blocks().size(); ++b) {
    const int size = (b % 2 == 0) ? 3 * kJoints : 3;
    for (int i = 0; i < size; ++i) ptr.push_back(obj.blocks()[b] + i);
  }
  std::vector<double> m(size_t(n), 0.0), v(size_t(n), 0.0), g, prev(size_t(n), 0.0);
  for (int i = 0; i < n; ++i) prev[size_t(i)] = *ptr[size_t(i)];
  const double b1 = 0.9, b2 = 0.999, eps = 1e-8;
  const auto t0 = std::chrono::steady_clock::now();
  int it = 0;
  r.message = "ran all iterations";
  for (; it < o.iterations; ++it) {
    double cost = 0;
    if (!obj.problem().Evaluate(eo, &cost, nullptr, &g, nullptr)) {
      // A step put a joint behind the camera: go back to the last good point and stop.
      for (int i = 0; i < n; ++i) *ptr[size_t(i)] = prev[size_t(i)];
      r.message = "stopped: a step left the objective undefined (a joint behind the camera)";
      break;
    }
    if (o.verbose && it % 100 == 0) std::printf("adamw %5d  loss %.6e\n", it, cost);
    const double c1 = 1 - std::pow(b1, it + 1), c2 = 1 - std::pow(b2, it + 1);
    for (int i = 0; i < n; ++i) {
      double& x = *ptr[size_t(i)];
      prev[size_t(i)] = x;
      x -= o.lr * o.weight_decay * x;
      m[size_t(i)] = b1 * m[size_t(i)] + (1 - b1) * g[size_t(i)];
      v[size_t(i)] = b2 * v[size_t(i)] + (1 - b2) * g[size_t(i)] * g[size_t(i)];
      x -= o.lr * (m[size_t(i)] / c1) / (std::sqrt(v[size_t(i)] / c2) + eps);
    }
    if (o.on_iteration) o.on_iteration(it + 1, o.iterations);
  }
  r.seconds = since(t0);
  r.iterations = it;
}

}  // namespace

int default_iterations(SolverKind s) { return s == SolverKind::Ceres ? 100 : 1000; }

SolveReport solve(TrackObjective& obj, const SolveOptions& opts) {
  SolveOptions o = opts;
  if (o.iterations <= 0) o.iterations = default_iterations(o.solver);
  SolveReport r;
  r.solver = o.solver == SolverKind::Ceres ? "ceres" : "adamw";
  r.initial = obj.evaluate();
  if (obj.parameter_count() > 0) {
    if (o.solver == SolverKind::Ceres) solve_ceres(obj, o, r);
    else solve_adamw(obj, o, r);
  } else {
    r.message = "no valid frame: nothing to optimise";
  }
  r.final = obj.evaluate();
  return r;
}

}  // namespace haptic::refine
