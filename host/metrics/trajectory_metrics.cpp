#include "host/metrics/trajectory_metrics.h"

#include "host/metrics/similarity.h"

#include <Eigen/Core>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>

namespace haptic::metrics {

namespace {

using Frame = Eigen::Map<const Eigen::Matrix3Xd>;

// A frame's joints as a 3 x J matrix: row-major (J, 3) memory is column-major (3, J).
Frame frame(const Trajectory& tr, int64_t t) {
  return Frame(tr.xyz.data() + t * tr.joints * 3, 3, tr.joints);
}

bool is_valid(const Trajectory& tr, int64_t t) { return tr.valid.empty() || tr.valid[t] != 0; }

// Mean over columns of the point-to-point distance.
double mean_distance(const Eigen::Matrix3Xd& a, const Eigen::Matrix3Xd& b) {
  return (a - b).colwise().norm().mean();
}

void check_sizes(const Trajectory& tr, const char* what) {
  const size_t n = static_cast<size_t>(tr.frames * tr.joints * 3);
  if (tr.frames < 0 || tr.joints < 1 || tr.xyz.size() != n)
    throw std::invalid_argument(std::string("evaluate_track: ") + what + " joints hold " +
                                std::to_string(tr.xyz.size()) + " values, expected " + std::to_string(n));
  if (!tr.valid.empty() && tr.valid.size() != static_cast<size_t>(tr.frames))
    throw std::invalid_argument(std::string("evaluate_track: ") + what + " valid has the wrong length");
}

void check_2d(const Keypoints2D& k, int64_t frames, int64_t joints, bool need_boxes, const char* what) {
  auto bad = [&](const char* field) {
    throw std::invalid_argument(std::string("evaluate_track: ") + what + " " + field + " has the wrong size");
  };
  if (k.uv.size() != static_cast<size_t>(frames * joints * 2)) bad("keypoints");
  if (!k.confidence.empty() && k.confidence.size() != static_cast<size_t>(frames * joints)) bad("confidence");
  if (need_boxes && k.boxes.size() != static_cast<size_t>(frames * 4)) bad("boxes");
}

void clip_pck(const std::vector<int64_t>& frames, int64_t joints, const Keypoints2D& pred,
              const Keypoints2D& gt, std::map<std::string, double>& out) {
  const auto& thr = pck_thresholds();
  std::vector<int64_t> hits(thr.size(), 0);
  int64_t labelled = 0;
  for (int64_t t : frames) {
    const double* box = gt.boxes.data() + t * 4;
    const double side = std::max(box[2] - box[0], box[3] - box[1]);
    for (int64_t j = 0; j < joints; ++j) {
      const int64_t k = t * joints + j;
      if (!gt.confidence.empty() && !(gt.confidence[k] > 0)) continue;
      ++labelled;
      const double dist = std::hypot(pred.uv[2 * k] - gt.uv[2 * k], pred.uv[2 * k + 1] - gt.uv[2 * k + 1]);
      for (size_t i = 0; i < thr.size(); ++i)
        if (dist < thr[i] * side) ++hits[i];
    }
  }
  if (labelled == 0) return;
  for (size_t i = 0; i < thr.size(); ++i) out[pck_name(thr[i])] = double(hits[i]) / double(labelled);
}

}  // namespace

std::vector<ClipRange> split_clips(int64_t frames, int64_t clip_length) {
  if (clip_length < 2) throw std::invalid_argument("split_clips: clip length must be at least 2");
  std::vector<ClipRange> clips;
  if (frames <= 0) return clips;
  for (int64_t b = 0; b < frames; b += clip_length) clips.push_back({b, std::min(b + clip_length, frames)});
  if (clips.size() > 1 && clips.back().end - clips.back().begin < 2) {
    clips.pop_back();
    clips.back().end = frames;
  }
  return clips;
}

std::string pck_name(double threshold) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "PCK@%g", threshold);
  return buf;
}

TrackMetrics evaluate_track(const Trajectory& pred, const Trajectory& gt, const EvalOptions& opt,
                            const Keypoints2D* pred_2d, const Keypoints2D* gt_2d,
                            const Trajectory* pred_world, const Trajectory* gt_world) {
  check_sizes(pred, "prediction");
  check_sizes(gt, "ground truth");
  if (pred.frames != gt.frames || pred.joints != gt.joints)
    throw std::invalid_argument("evaluate_track: prediction and ground truth differ in frames or joints");
  const int64_t J = gt.joints;
  const bool with_pck = pred_2d && gt_2d;
  if (with_pck) {
    check_2d(*pred_2d, gt.frames, J, false, "prediction");
    check_2d(*gt_2d, gt.frames, J, true, "ground truth");
  }

  const bool with_world = pred_world && gt_world;
  if (with_world) {
    check_sizes(*pred_world, "prediction (world)");
    check_sizes(*gt_world, "ground truth (world)");
    if (pred_world->frames != gt.frames || gt_world->frames != gt.frames || pred_world->joints != J ||
        gt_world->joints != J)
      throw std::invalid_argument("evaluate_track: world joints differ from the camera-frame ones in frames or joints");
  }

  TrackMetrics out;
  out.has_pck = with_pck;
  out.has_world = with_world;
  for (const ClipRange& clip : split_clips(gt.frames, opt.clip_length)) {
    std::vector<int64_t> frames;
    for (int64_t t = clip.begin; t < clip.end; ++t)
      if (is_valid(pred, t) && is_valid(gt, t)) frames.push_back(t);
    if (frames.size() < 2) {
      ++out.skipped_clips;
      continue;
    }
    const Eigen::Index n = static_cast<Eigen::Index>(frames.size());
    Eigen::Matrix3Xd p(3, n * J), g(3, n * J);
    for (Eigen::Index i = 0; i < n; ++i) {
      p.middleCols(i * J, J) = frame(pred, frames[i]);
      g.middleCols(i * J, J) = frame(gt, frames[i]);
    }

    ClipMetrics cm;
    cm.range = clip;
    cm.valid_frames = n;

    const Similarity ga = fit_similarity(p, g);
    const Eigen::Matrix3Xd p_ga = ga.apply(p);
    cm.values[kGa] = mean_distance(p_ga, g);

    const Similarity fa = fit_similarity(p.leftCols(J), g.leftCols(J));
    cm.values[kFa] = mean_distance(fa.apply(p), g);

    double pa = 0;
    for (Eigen::Index i = 0; i < n; ++i) {
      const Eigen::Matrix3Xd pf = p.middleCols(i * J, J), gf = g.middleCols(i * J, J);
      pa += mean_distance(fit_similarity(pf, gf).apply(pf), gf);
    }
    cm.values[kPa] = pa / double(n);

    // Column blocks of p_ga/g are the valid frames in order; a triple needs consecutive frames.
    double acc = 0;
    int64_t triples = 0;
    for (Eigen::Index i = 1; i + 1 < n; ++i) {
      if (frames[i - 1] != frames[i] - 1 || frames[i + 1] != frames[i] + 1) continue;
      auto second_diff = [&](const Eigen::Matrix3Xd& x) -> Eigen::Matrix3Xd {
        return x.middleCols((i - 1) * J, J) - 2 * x.middleCols(i * J, J) + x.middleCols((i + 1) * J, J);
      };
      acc += mean_distance(second_diff(p_ga), second_diff(g));
      ++triples;
    }
    if (triples > 0) cm.values[kAcc] = acc / double(triples);

    if (with_world) {
      Eigen::Matrix3Xd pw(3, n * J), gw(3, n * J);
      for (Eigen::Index i = 0; i < n; ++i) {
        pw.middleCols(i * J, J) = frame(*pred_world, frames[i]);
        gw.middleCols(i * J, J) = frame(*gt_world, frames[i]);
      }
      cm.values[kW] = mean_distance(fit_similarity(pw, gw).apply(pw), gw);
    }

    if (with_pck) clip_pck(frames, J, *pred_2d, *gt_2d, cm.values);
    out.clips.push_back(std::move(cm));
  }
  return out;
}

std::vector<std::string> metric_order(bool with_pck, bool with_world) {
  std::vector<std::string> names = {kGa, kFa, kPa, kAcc};
  if (with_world) names.push_back(kW);
  if (with_pck)
    for (double t : pck_thresholds()) names.push_back(pck_name(t));
  return names;
}

Summary summarize(const std::vector<const TrackMetrics*>& tracks, double length_scale) {
  Summary s;
  bool any_pck = false, any_world = false;
  for (const TrackMetrics* tr : tracks) any_pck = any_pck || tr->has_pck, any_world = any_world || tr->has_world;
  for (const std::string& name : metric_order(any_pck, any_world)) {
    const bool is_length = name.rfind("PCK@", 0) != 0;
    double sum = 0;
    int64_t count = 0;
    for (const TrackMetrics* tr : tracks)
      for (const ClipMetrics& c : tr->clips)
        if (auto it = c.values.find(name); it != c.values.end()) {
          sum += it->second;
          ++count;
        }
    s.means[name] = count ? std::optional<double>(sum / double(count) * (is_length ? length_scale : 1.0))
                          : std::nullopt;
  }
  for (const TrackMetrics* tr : tracks) {
    s.clips += static_cast<int64_t>(tr->clips.size());
    s.skipped_clips += tr->skipped_clips;
  }
  return s;
}

}  // namespace haptic::metrics
