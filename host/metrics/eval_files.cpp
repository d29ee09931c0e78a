#include "host/metrics/eval_files.h"

#include "model/io/array.h"
#include "model/io/npz.h"

#include <Eigen/Core>

#include <Eigen/LU>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <set>

namespace haptic::metrics {

namespace fs = std::filesystem;

namespace {

std::vector<std::string> npz_ids(const fs::path& dir) {
  std::vector<std::string> ids;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.is_regular_file() && e.path().extension() == ".npz") ids.push_back(e.path().stem().string());
  std::sort(ids.begin(), ids.end());
  return ids;
}

void require_exists(const std::string& path, const char* what) {
  if (!fs::exists(path)) throw InputError(std::string(what) + " '" + path + "' does not exist");
}

std::vector<uint8_t> read_valid(const ArrayMap& m, int64_t frames, const std::string& where) {
  if (!m.count("valid")) return {};
  const Array& a = require(m, "valid", std::vector<int64_t>{frames}, where);
  std::vector<uint8_t> v;
  for (double x : a.to_f64()) v.push_back(x != 0 && !std::isnan(x));
  return v;
}

bool frame_valid(const std::vector<uint8_t>& valid, int64_t t) { return valid.empty() || valid[t]; }

// The values of frame t (row-major blocks of `per_frame`) must be finite where the frame is valid.
void require_finite(const std::vector<double>& v, int64_t per_frame, const std::vector<uint8_t>& valid,
                    const std::string& key, const std::string& where) {
  const int64_t frames = per_frame ? static_cast<int64_t>(v.size()) / per_frame : 0;
  for (int64_t t = 0; t < frames; ++t) {
    if (!frame_valid(valid, t)) continue;
    for (int64_t i = 0; i < per_frame; ++i)
      if (!std::isfinite(v[t * per_frame + i]))
        throw InputError(where + ": array '" + key + "' has a non-finite value in frame " + std::to_string(t) +
                         ", which is marked valid");
  }
}

Trajectory read_joints(const ArrayMap& m, const std::string& where) {
  const Array& a = require(m, "joints", std::vector<int64_t>{-1, -1, 3}, where);
  Trajectory tr;
  tr.frames = a.dim(0);
  tr.joints = a.dim(1);
  if (tr.joints < 1) throw InputError(where + ": array 'joints' has shape " + a.shape_str() + ", expected (T, J, 3) with J >= 1");
  tr.xyz = a.to_f64();
  tr.valid = read_valid(m, tr.frames, where);
  require_finite(tr.xyz, tr.joints * 3, tr.valid, "joints", where);
  return tr;
}

// World joints from `world_joints`, else from `cam_T_world` and the camera-frame joints; none
// when the file has neither.
std::optional<Trajectory> read_world(const ArrayMap& m, const Trajectory& cam, const std::string& where) {
  Trajectory w = cam;
  const int64_t T = cam.frames, J = cam.joints;
  if (m.count("world_joints")) {
    w.xyz = require(m, "world_joints", std::vector<int64_t>{T, J, 3}, where).to_f64();
    require_finite(w.xyz, J * 3, w.valid, "world_joints", where);
    return w;
  }
  if (!m.count("cam_T_world")) return std::nullopt;
  const std::vector<double> P = require(m, "cam_T_world", std::vector<int64_t>{T, 4, 4}, where).to_f64();
  require_finite(P, 16, w.valid, "cam_T_world", where);
  for (int64_t t = 0; t < T; ++t) {
    if (!frame_valid(w.valid, t)) continue;
    const Eigen::Map<const Eigen::Matrix<double, 4, 4, Eigen::RowMajor>> C(P.data() + t * 16);
    const Eigen::Matrix3d R = C.topLeftCorner<3, 3>();
    // 1e-4: float32 storage of a rotation leaves ~1e-7; a matrix further off is not a pose.
    if ((R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() > 1e-4 || !(R.determinant() > 0))
      throw InputError(where + ": array 'cam_T_world' frame " + std::to_string(t) +
                       " is not a rigid world -> camera transform (rotation orthonormal within 1e-4, det +1)");
    const Eigen::Vector3d tr = C.topRightCorner<3, 1>();
    for (int64_t j = 0; j < J; ++j) {
      double* p = w.xyz.data() + (t * J + j) * 3;
      const Eigen::Vector3d x = R.transpose() * (Eigen::Vector3d(p[0], p[1], p[2]) - tr);
      p[0] = x[0], p[1] = x[1], p[2] = x[2];
    }
  }
  return w;
}

}  // namespace

std::vector<TrackPair> pair_tracks(const std::string& pred, const std::string& gt) {
  require_exists(pred, "--pred");
  require_exists(gt, "--gt");
  const bool pred_dir = fs::is_directory(pred), gt_dir = fs::is_directory(gt);
  std::vector<TrackPair> pairs;
  if (!pred_dir) {
    const std::string id = fs::path(pred).stem().string();
    std::string g = gt;
    if (gt_dir) {
      g = (fs::path(gt) / (id + ".npz")).string();
      if (!fs::exists(g)) throw InputError("--gt folder '" + gt + "' has no '" + id + ".npz' for prediction '" + pred + "'");
    }
    pairs.push_back({id, pred, g});
    return pairs;
  }
  const std::vector<std::string> ids = npz_ids(pred);
  if (ids.empty()) throw InputError("--pred folder '" + pred + "' holds no <track>.npz");
  if (!gt_dir) {
    if (ids.size() != 1)
      throw InputError("--pred folder '" + pred + "' holds " + std::to_string(ids.size()) +
                       " tracks but --gt '" + gt + "' is one file; give a --gt folder of <track>.npz");
    pairs.push_back({ids[0], (fs::path(pred) / (ids[0] + ".npz")).string(), gt});
    return pairs;
  }
  const std::vector<std::string> gt_ids = npz_ids(gt);
  const std::set<std::string> have(ids.begin(), ids.end()), want(gt_ids.begin(), gt_ids.end());
  for (const auto& id : gt_ids)
    if (!have.count(id)) throw InputError("--pred folder '" + pred + "' has no '" + id + ".npz' for ground-truth track '" + id + "' in '" + gt + "'");
  for (const auto& id : ids) {
    if (!want.count(id)) throw InputError("--gt folder '" + gt + "' has no '" + id + ".npz' for predicted track '" + id + "' in '" + pred + "'");
    pairs.push_back({id, (fs::path(pred) / (id + ".npz")).string(), (fs::path(gt) / (id + ".npz")).string()});
  }
  return pairs;
}

TrackData load_track(const TrackPair& pair) {
  return track_data(read_npz(pair.pred_path), pair.pred_path, read_npz(pair.gt_path), pair.gt_path);
}

TrackData track_data(const ArrayMap& pm, const std::string& pw, const ArrayMap& gm, const std::string& gw) {
  TrackData d;
  d.pred = read_joints(pm, pw);
  d.gt = read_joints(gm, gw);
  if (d.pred.frames != d.gt.frames)
    throw InputError("frame counts differ: '" + pw + "' array 'joints' has " + std::to_string(d.pred.frames) +
                     " frames, '" + gw + "' array 'joints' has " + std::to_string(d.gt.frames));
  if (d.pred.joints != d.gt.joints)
    throw InputError("joint counts differ: '" + pw + "' array 'joints' has " + std::to_string(d.pred.joints) +
                     " joints, '" + gw + "' array 'joints' has " + std::to_string(d.gt.joints));
  const int64_t T = d.gt.frames, J = d.gt.joints;
  {
    auto pred_w = read_world(pm, d.pred, pw);
    auto gt_w = read_world(gm, d.gt, gw);
    if (pred_w && gt_w) d.pred_world = std::move(pred_w), d.gt_world = std::move(gt_w);
  }

  const bool gt_kp = gm.count("keypoints_2d") != 0;
  if (!gt_kp) return d;
  if (!gm.count("boxes"))
    throw InputError(gw + ": has 'keypoints_2d' but no array 'boxes' (T, 4), which PCK needs for its thresholds");
  const Array& kp = require(gm, "keypoints_2d", std::vector<int64_t>{T, J, -1}, gw);
  const int64_t c = kp.dim(2);
  if (c != 2 && c != 3)
    throw InputError(gw + ": array 'keypoints_2d' has shape " + kp.shape_str() + ", expected (" + std::to_string(T) +
                     ", " + std::to_string(J) + ", 2 or 3)");
  Keypoints2D g;
  const std::vector<double> raw = kp.to_f64();
  for (int64_t k = 0; k < T * J; ++k) {
    g.uv.push_back(raw[k * c]);
    g.uv.push_back(raw[k * c + 1]);
    if (c == 3) g.confidence.push_back(raw[k * c + 2]);
  }
  g.boxes = require(gm, "boxes", std::vector<int64_t>{T, 4}, gw).to_f64();
  for (int64_t t = 0; t < T; ++t) {
    if (!frame_valid(d.gt.valid, t)) continue;
    for (int64_t j = 0; j < J; ++j) {
      const int64_t k = t * J + j;
      if (!g.confidence.empty() && !std::isfinite(g.confidence[k]))
        throw InputError(gw + ": array 'keypoints_2d' has a non-finite confidence in frame " + std::to_string(t));
      if ((g.confidence.empty() || g.confidence[k] > 0) && !(std::isfinite(g.uv[2 * k]) && std::isfinite(g.uv[2 * k + 1])))
        throw InputError(gw + ": array 'keypoints_2d' has a non-finite labelled point in frame " + std::to_string(t) +
                         ", which is marked valid");
    }
    const double* b = g.boxes.data() + t * 4;
    const double side = std::max(b[2] - b[0], b[3] - b[1]);
    if (!(std::isfinite(side) && side > 0))
      throw InputError(gw + ": array 'boxes' frame " + std::to_string(t) +
                       " is not a box of positive size (x1, y1, x2, y2), which PCK needs");
  }

  if (!pm.count("keypoints_2d"))
    throw InputError(pw + ": missing array 'keypoints_2d' (T, J, 2), needed for PCK because '" + gw + "' has 2D keypoints");
  Keypoints2D p;
  p.uv = require(pm, "keypoints_2d", std::vector<int64_t>{T, J, 2}, pw).to_f64();
  require_finite(p.uv, J * 2, d.pred.valid, "keypoints_2d", pw);
  d.pred_2d = std::move(p);
  d.gt_2d = std::move(g);
  return d;
}

}  // namespace haptic::metrics
