#pragma once
// Minimising a TrackObjective: Ceres' Levenberg-Marquardt on the residuals (the default), or
// the paper's baseline, AdamW (PyTorch's update rule) on the gradient of the same objective,
// from the same automatic derivatives (Problem::Evaluate through the same cost functions).
#include "host/refine/refine_objective.h"

#include <functional>
#include <string>

namespace haptic::refine {

enum class SolverKind { Ceres, AdamW };

struct SolveOptions {
  SolverKind solver = SolverKind::Ceres;
  int iterations = 0;  // 0: the solver's default (Ceres 100 at most, AdamW 1000)
  double lr = 1e-3;    // AdamW: the paper's learning rate; betas 0.9/0.999, eps 1e-8
  double weight_decay = 0.01;  // AdamW (PyTorch's default), on the offsets from the prediction
  int threads = 1;
  bool verbose = false;  // Ceres' per-iteration log / AdamW's loss every 100 steps, on stdout
  // Called after each iteration with the number done and the most there will be (progress).
  std::function<void(int done, int most)> on_iteration;
};

struct SolveReport {
  std::string solver;
  int iterations = 0;  // done (Ceres: may stop earlier, on convergence)
  double seconds = 0;  // the minimisation alone
  TermValues initial, final;
  std::string message;  // Ceres' termination message, or how AdamW ended
};

int default_iterations(SolverKind s);

// Leaves the parameters of `obj` at the solution.
SolveReport solve(TrackObjective& obj, const SolveOptions& o);

}  // namespace haptic::refine
