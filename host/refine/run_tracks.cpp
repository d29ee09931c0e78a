#include "host/refine/run_tracks.h"

#include "host/trajectory.h"
#include "model/io/array.h"
#include "model/io/npz.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>

namespace haptic::refine {

namespace fs = std::filesystem;

namespace {

std::vector<float> f32(const Array& a) { return a.to_f32(); }

}  // namespace

TrackResult read_track_npz(const std::string& path) {
  const ArrayMap m = read_npz(path);
  const auto strings = read_npz_strings(path);
  TrackResult t;
  t.id = fs::path(path).stem().string();
  const Array& joints = require(m, "joints", {-1, -1, 3}, path);
  const int64_t T = joints.dim(0);
  t.frames = int(T);
  t.K = int(joints.dim(1));
  const Array& verts = require(m, "vertices", {T, -1, 3}, path);
  t.V = int(verts.dim(1));
  for (double v : require(m, "valid", {T}, path).to_f64()) t.valid.push_back(v != 0);
  t.interpolated.assign(size_t(T), 0);
  t.boxes = f32(require(m, "boxes", {T, 4}, path));
  t.global_orient = f32(require(m, "global_orient", {T, 3, 3}, path));
  t.hand_pose = f32(require(m, "hand_pose", {T, kJoints - 1, 3, 3}, path));
  t.betas = f32(require(m, "betas", {T, 10}, path));
  t.pred_cam = f32(require(m, "pred_cam", {T, 3}, path));
  t.depth = f32(require(m, "depth", {T}, path));
  t.transl = f32(require(m, "transl", {T, 3}, path));
  t.joints = f32(joints);
  t.vertices = f32(verts);
  t.keypoints_2d = f32(require(m, "keypoints_2d", {T, t.K, 2}, path));
  try {
    t.faces = require(m, "faces", {-1, 3}, path).to_i64();
  } catch (const InputError& e) {
    if (std::string(e.what()).rfind(path, 0) == 0) throw;  // already names the file
    throw InputError(path + ": 'faces' holds " + e.what());
  }
  const std::vector<float> k = f32(require(m, "intrinsics", {4}, path));
  t.intr = {k[0], k[1], k[2], k[3]};
  if (!(t.intr.fx > 0))
    throw InputError(path + ": array 'intrinsics' has f_x " + std::to_string(t.intr.fx) + ", expected > 0");
  auto side = strings.find("side");
  if (side == strings.end() || (side->second != "left" && side->second != "right"))
    throw InputError(path + ": missing text member 'side' (expected \"left\" or \"right\")");
  t.left = side->second == "left";
  // The run's world frame (issue 18) travels with the track, so the refined world arrays are
  // the refined camera arrays moved by the same poses. A run from before world outputs has none.
  if (m.count("cam_T_world")) {
    const std::vector<double> poses = require(m, "cam_T_world", {T, 4, 4}, path).to_f64();
    for (int64_t f = 0; f < T; ++f)
      for (int i = 0; i < 16; ++i)
        if (!std::isfinite(poses[size_t(f) * 16 + size_t(i)]))
          throw InputError(path + ": array 'cam_T_world' has a non-finite value in frame " + std::to_string(f));
    t.cam_T_world = poses;
    auto src = strings.find("camera_source");
    t.camera_source = src == strings.end() ? "unknown" : src->second;
  }
  for (int64_t f = 0; f < T; ++f) {
    if (!t.valid[size_t(f)]) continue;
    auto finite = [&](const std::vector<float>& v, size_t per, const char* key) {
      for (size_t i = 0; i < per; ++i)
        if (!std::isfinite(v[size_t(f) * per + i]))
          throw InputError(path + ": array '" + key + "' has a non-finite value in frame " + std::to_string(f) +
                           ", which is marked valid");
    };
    finite(t.global_orient, 9, "global_orient");
    finite(t.hand_pose, (kJoints - 1) * 9, "hand_pose");
    finite(t.betas, 10, "betas");
    finite(t.transl, 3, "transl");
  }
  return t;
}

RunFolder read_run_folder(const std::string& dir) {
  RunFolder r;
  r.dir = dir;
  if (!fs::is_directory(dir)) throw InputError("--run " + dir + ": not a folder (expected a `haptic run` output folder)");
  std::vector<std::string> ids;
  const fs::path summary = fs::path(dir) / "summary.json";
  if (fs::exists(summary)) {
    std::ifstream f(summary);
    try {
      r.summary = nlohmann::json::parse(f);
    } catch (const nlohmann::json::exception& e) {
      throw InputError(summary.string() + ": malformed JSON: " + e.what());
    }
    if (r.summary.contains("tracks") && r.summary["tracks"].is_array())
      for (const auto& t : r.summary["tracks"])
        if (t.is_object() && t.contains("id") && t["id"].is_string()) ids.push_back(t["id"].get<std::string>());
  }
  if (ids.empty()) {
    for (const auto& e : fs::directory_iterator(dir))
      if (e.is_regular_file() && e.path().extension() == ".npz") ids.push_back(e.path().stem().string());
    std::sort(ids.begin(), ids.end());
  }
  if (ids.empty()) throw InputError("--run " + dir + ": no tracks (no summary.json listing them, no <track>.npz)");
  for (const auto& id : ids) {
    const fs::path p = fs::path(dir) / (id + ".npz");
    if (!fs::exists(p)) throw InputError(p.string() + ": missing (summary.json lists track '" + id + "')");
    r.tracks.push_back(read_track_npz(p.string()));
  }
  return r;
}

TrackInput track_input(const TrackResult& run, const TrackKeypoints* kp, double confidence, BetasMode betas) {
  TrackInput in;
  const int T = run.frames;
  in.frames = T;
  in.left = run.left;
  in.intr = run.intr;
  in.valid = run.valid;
  in.confidence = confidence;
  in.rotations.assign(size_t(T) * kJoints * 9, 0.0);
  in.transl.assign(size_t(T) * 3, 0.0);
  for (int t = 0; t < T; ++t) {
    double* R = &in.rotations[size_t(t) * kJoints * 9];
    for (int e = 0; e < 9; ++e) R[e] = run.global_orient[size_t(t) * 9 + e];
    for (int e = 0; e < (kJoints - 1) * 9; ++e) R[9 + e] = run.hand_pose[size_t(t) * (kJoints - 1) * 9 + e];
    // The run stores the mirrored-back (camera) translation; the network's is x -> -x of it.
    for (int c = 0; c < 3; ++c) in.transl[size_t(t) * 3 + c] = run.transl[size_t(t) * 3 + c];
    if (run.left) in.transl[size_t(t) * 3] = -in.transl[size_t(t) * 3];
  }
  const int nb = 10;
  in.betas = run.betas;
  if (betas == BetasMode::TrackMean) {
    std::vector<double> mean(nb, 0.0);
    int n = 0;
    for (int t = 0; t < T; ++t)
      if (run.valid[size_t(t)]) {
        ++n;
        for (int b = 0; b < nb; ++b) mean[size_t(b)] += run.betas[size_t(t) * nb + b];
      }
    for (int t = 0; t < T && n > 0; ++t)
      for (int b = 0; b < nb; ++b) in.betas[size_t(t) * nb + b] = float(mean[size_t(b)] / n);
  }
  if (kp) in.keypoints = kp->xyc;
  return in;
}

TrackResult refined_track(const TrackResult& run, const TrackInput& in, const TrackObjective& obj,
                          const ref::ManoRef& mano) {
  TrackResult out = run;
  std::vector<float> R, tr;
  obj.pose(R, tr);
  const ManoModel& m = mano.model();
  const int T = run.frames, V = m.V, K = m.num_out_joints(), nb = m.nb;
  if (V != run.V || K != run.K)
    throw InputError("track '" + run.id + "': the hand model has " + std::to_string(V) + " vertices and " +
                     std::to_string(K) + " joints, the run's track " + std::to_string(run.V) + " and " +
                     std::to_string(run.K) + " (refine with the run's hand model: --mano)");
  const ref::ManoOutput mo = mano.forward(R.data(), in.betas.data(), T);
  for (int t = 0; t < T; ++t) {
    if (!run.valid[size_t(t)]) continue;
    std::copy_n(&R[size_t(t) * kJoints * 9], 9, &out.global_orient[size_t(t) * 9]);
    std::copy_n(&R[size_t(t) * kJoints * 9 + 9], (kJoints - 1) * 9, &out.hand_pose[size_t(t) * (kJoints - 1) * 9]);
    std::copy_n(&in.betas[size_t(t) * nb], nb, &out.betas[size_t(t) * nb]);
    const Vec3 t3 = {tr[size_t(t) * 3], tr[size_t(t) * 3 + 1], tr[size_t(t) * 3 + 2]};
    const float zero[3] = {0, 0, 0};
    to_camera(zero, 1, t3, run.left, &out.transl[size_t(t) * 3]);
    out.depth[size_t(t)] = t3[2];
    to_camera(&mo.vertices[size_t(t) * V * 3], size_t(V), t3, run.left, &out.vertices[size_t(t) * V * 3]);
    to_camera(&mo.joints[size_t(t) * K * 3], size_t(K), t3, run.left, &out.joints[size_t(t) * K * 3]);
    project(&out.joints[size_t(t) * K * 3], size_t(K), run.intr, &out.keypoints_2d[size_t(t) * K * 2]);
  }
  return out;
}

TrackStats track_stats(const TrackResult& t, const TrackKeypoints* kp, double confidence) {
  TrackStats s;
  const int T = t.frames, K = t.K;
  if (kp) {
    double sum = 0;
    for (int f = 0; f < T; ++f) {
      if (!t.valid[size_t(f)]) continue;
      for (int k = 0; k < K; ++k) {
        const float* o = &kp->xyc[(size_t(f) * K + k) * 3];
        if (!(o[2] >= confidence)) continue;
        const float* p = &t.keypoints_2d[(size_t(f) * K + k) * 2];
        sum += std::hypot(double(p[0]) - o[0], double(p[1]) - o[1]);
        ++s.points;
      }
    }
    s.keypoint_error_px = s.points ? sum / s.points : 0.0;
  }
  double a3 = 0, a2 = 0;
  int n = 0;
  for (int f = 1; f + 1 < T; ++f) {
    if (!t.valid[size_t(f - 1)] || !t.valid[size_t(f)] || !t.valid[size_t(f + 1)]) continue;
    for (int k = 0; k < K; ++k) {
      double d3 = 0, d2 = 0;
      for (int c = 0; c < 3; ++c) {
        const double a = double(t.joints[(size_t(f - 1) * K + k) * 3 + c]) - 2.0 * t.joints[(size_t(f) * K + k) * 3 + c] +
                         t.joints[(size_t(f + 1) * K + k) * 3 + c];
        d3 += a * a;
      }
      for (int c = 0; c < 2; ++c) {
        const double a = double(t.keypoints_2d[(size_t(f - 1) * K + k) * 2 + c]) -
                         2.0 * t.keypoints_2d[(size_t(f) * K + k) * 2 + c] + t.keypoints_2d[(size_t(f + 1) * K + k) * 2 + c];
        d2 += a * a;
      }
      a3 += std::sqrt(d3);
      a2 += std::sqrt(d2);
      ++n;
    }
  }
  if (n) {
    s.accel_3d_mm = 1000.0 * a3 / n;
    s.accel_2d_px = a2 / n;
  }
  return s;
}

}  // namespace haptic::refine
