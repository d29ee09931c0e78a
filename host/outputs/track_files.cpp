#include "host/outputs/track_files.h"

#include "host/camera/world_frame.h"
#include "model/io/atomic_file.h"
#include "model/io/npz.h"

#include <charconv>
#include <stdexcept>
#include <system_error>

namespace haptic {

namespace {

void expect_size(const std::string& where, const char* field, size_t got, size_t want) {
  if (got != want)
    throw std::invalid_argument(where + ": track field '" + field + "' has " +
                                std::to_string(got) + " values, expected " +
                                std::to_string(want));
}

// nlohmann stores numbers as double, so a float would print as 0.10000000149011612; going
// through the float's shortest decimal keeps the text short and still exact for a float reader.
double readable(float v) {
  char buf[32];
  auto r = std::to_chars(buf, buf + sizeof(buf), v);
  double d = 0;
  std::from_chars(buf, r.ptr, d);
  return d;
}

nlohmann::ordered_json vec(const float* p, int n) {
  nlohmann::ordered_json a = nlohmann::ordered_json::array();
  for (int i = 0; i < n; ++i) a.push_back(readable(p[i]));
  return a;
}

// rows x cols as nested arrays.
nlohmann::ordered_json mat(const float* p, int rows, int cols) {
  nlohmann::ordered_json a = nlohmann::ordered_json::array();
  for (int r = 0; r < rows; ++r) a.push_back(vec(p + r * cols, cols));
  return a;
}

}  // namespace

void check_track_result(const TrackResult& t, const std::string& where) {
  if (t.frames < 0 || t.V <= 0 || t.K <= 0)
    throw std::invalid_argument(where + ": track '" + t.id + "' has frames " +
                                std::to_string(t.frames) + ", V " + std::to_string(t.V) +
                                ", K " + std::to_string(t.K) + " (expected V, K > 0)");
  const size_t T = static_cast<size_t>(t.frames), V = t.V, K = t.K;
  expect_size(where, "valid", t.valid.size(), T);
  if (!t.interpolated.empty()) expect_size(where, "interpolated", t.interpolated.size(), T);
  expect_size(where, "boxes", t.boxes.size(), T * 4);
  expect_size(where, "global_orient", t.global_orient.size(), T * 9);
  expect_size(where, "hand_pose", t.hand_pose.size(), T * 15 * 9);
  expect_size(where, "betas", t.betas.size(), T * 10);
  expect_size(where, "pred_cam", t.pred_cam.size(), T * 3);
  expect_size(where, "depth", t.depth.size(), T);
  expect_size(where, "transl", t.transl.size(), T * 3);
  expect_size(where, "joints", t.joints.size(), T * K * 3);
  expect_size(where, "vertices", t.vertices.size(), T * V * 3);
  expect_size(where, "keypoints_2d", t.keypoints_2d.size(), T * K * 2);
  if (!t.cam_T_world.empty()) expect_size(where, "cam_T_world", t.cam_T_world.size(), T * 16);
  if (t.faces.empty() || t.faces.size() % 3 != 0)
    throw std::invalid_argument(where + ": track field 'faces' has " +
                                std::to_string(t.faces.size()) +
                                " values, expected a positive multiple of 3");
  for (int64_t f : t.faces)
    if (f < 0 || f >= t.V)
      throw std::invalid_argument(where + ": track field 'faces' holds vertex id " +
                                  std::to_string(f) + ", expected 0.." + std::to_string(t.V - 1));
}

ArrayMap track_npz_arrays(const TrackResult& t, const std::string& where) {
  check_track_result(t, where);
  const int64_t T = t.frames, V = t.V, K = t.K, F = static_cast<int64_t>(t.faces.size() / 3);
  ArrayMap a;
  a["valid"] = Array::boolean({T}, std::vector<bool>(t.valid.begin(), t.valid.end()));
  // 1 where the frame had no box and its box was filled in (gap rule, host/track_boxes.h): the
  // result there is the network's guess on an interpolated crop, not an observed hand.
  std::vector<bool> interp(size_t(T), false);
  for (size_t i = 0; i < t.interpolated.size(); ++i) interp[i] = t.interpolated[i] != 0;
  a["interpolated"] = Array::boolean({T}, interp);
  a["boxes"] = Array::f32({T, 4}, t.boxes);
  a["global_orient"] = Array::f32({T, 3, 3}, t.global_orient);
  a["hand_pose"] = Array::f32({T, 15, 3, 3}, t.hand_pose);
  a["betas"] = Array::f32({T, 10}, t.betas);
  a["pred_cam"] = Array::f32({T, 3}, t.pred_cam);
  a["depth"] = Array::f32({T}, t.depth);
  a["transl"] = Array::f32({T, 3}, t.transl);
  a["joints"] = Array::f32({T, K, 3}, t.joints);
  a["vertices"] = Array::f32({T, V, 3}, t.vertices);
  a["keypoints_2d"] = Array::f32({T, K, 2}, t.keypoints_2d);
  a["faces"] = Array::i64({F, 3}, t.faces);
  a["intrinsics"] = Array::f32({4}, {t.intr.fx, t.intr.fy, t.intr.cx, t.intr.cy});
  // The world frame (issue 18): the camera-space arrays moved by each frame's inverse pose.
  a["world_joints"] = Array::f32({T, K, 3}, world_points(t, t.joints, size_t(K)));
  a["world_vertices"] = Array::f32({T, V, 3}, world_points(t, t.vertices, size_t(V)));
  a["world_transl"] = Array::f32({T, 3}, world_points(t, t.transl, 1));
  std::vector<float> poses(size_t(T) * 16);
  for (int64_t f = 0; f < T; ++f) {
    const Eigen::Matrix4d m = track_cam_T_world(t, int(f));
    for (int r = 0; r < 4; ++r)
      for (int k = 0; k < 4; ++k) poses[size_t(f) * 16 + size_t(r) * 4 + size_t(k)] = float(m(r, k));
  }
  a["cam_T_world"] = Array::f32({T, 4, 4}, poses);
  return a;
}

std::map<std::string, std::string> track_npz_strings(const TrackResult& t) {
  return {{"side", t.left ? "left" : "right"}, {"camera_source", t.camera_source}};
}

void write_track_npz(const std::string& path, const TrackResult& t) {
  write_npz(path, track_npz_arrays(t, path), /*compress=*/true, track_npz_strings(t));
}

nlohmann::ordered_json track_json(const TrackResult& t, bool include_vertices) {
  check_track_result(t, "track '" + t.id + "'");
  using json = nlohmann::ordered_json;
  json j;
  j["id"] = t.id;
  j["side"] = t.left ? "left" : "right";
  j["num_frames"] = t.frames;
  j["intrinsics"] = {{"fx", readable(t.intr.fx)}, {"fy", readable(t.intr.fy)},
                     {"cx", readable(t.intr.cx)}, {"cy", readable(t.intr.cy)}};
  json faces = json::array();
  for (size_t f = 0; f < t.faces.size(); f += 3)
    faces.push_back({t.faces[f], t.faces[f + 1], t.faces[f + 2]});
  j["faces"] = std::move(faces);
  j["camera"] = {{"source", t.camera_source}, {"units", "metres"},
                 {"convention", "cam_T_world: world -> camera, x_cam = R x_world + t, OpenCV camera axes"}};
  const std::vector<float> wj = world_points(t, t.joints, size_t(t.K));
  const std::vector<float> wt = world_points(t, t.transl, 1);
  std::vector<float> wv;
  if (include_vertices) wv = world_points(t, t.vertices, size_t(t.V));
  json frames = json::array();
  for (int i = 0; i < t.frames; ++i) {
    json fr;
    fr["index"] = i;
    fr["valid"] = t.valid[i] != 0;
    fr["interpolated"] = !t.interpolated.empty() && t.interpolated[i] != 0;
    fr["box"] = vec(&t.boxes[i * 4], 4);
    const bool v = t.valid[i] != 0;
    fr["transl"] = v ? vec(&t.transl[i * 3], 3) : json(nullptr);
    fr["depth"] = v ? json(readable(t.depth[i])) : json(nullptr);
    fr["pred_cam"] = v ? vec(&t.pred_cam[i * 3], 3) : json(nullptr);
    fr["betas"] = v ? vec(&t.betas[i * 10], 10) : json(nullptr);
    fr["joints"] = v ? mat(&t.joints[size_t(i) * t.K * 3], t.K, 3) : json(nullptr);
    fr["keypoints_2d"] = v ? mat(&t.keypoints_2d[size_t(i) * t.K * 2], t.K, 2) : json(nullptr);
    fr["global_orient"] = v ? mat(&t.global_orient[i * 9], 3, 3) : json(nullptr);
    if (v) {
      json hp = json::array();
      for (int k = 0; k < 15; ++k) hp.push_back(mat(&t.hand_pose[(i * 15 + k) * 9], 3, 3));
      fr["hand_pose"] = std::move(hp);
    } else {
      fr["hand_pose"] = nullptr;
    }
    if (include_vertices)
      fr["vertices"] = v ? mat(&t.vertices[size_t(i) * t.V * 3], t.V, 3) : json(nullptr);
    {
      const Eigen::Matrix4d m = track_cam_T_world(t, i);
      float pose[16];
      for (int r = 0; r < 4; ++r)
        for (int k = 0; k < 4; ++k) pose[r * 4 + k] = float(m(r, k));
      fr["cam_T_world"] = mat(pose, 4, 4);  // known for every frame, with or without a hand
    }
    fr["world_transl"] = v ? vec(&wt[size_t(i) * 3], 3) : json(nullptr);
    fr["world_joints"] = v ? mat(&wj[size_t(i) * t.K * 3], t.K, 3) : json(nullptr);
    if (include_vertices)
      fr["world_vertices"] = v ? mat(&wv[size_t(i) * t.V * 3], t.V, 3) : json(nullptr);
    frames.push_back(std::move(fr));
  }
  j["frames"] = std::move(frames);
  return j;
}

void write_track_json(const std::string& path, const TrackResult& t, bool include_vertices) {
  check_track_result(t, path);
  const nlohmann::ordered_json j = track_json(t, include_vertices);
  std::string text = "{\n";
  for (const auto& [key, value] : j.items()) {
    if (key == "frames") continue;
    text += "  \"" + key + "\": " + value.dump() + ",\n";
  }
  text += "  \"frames\": [";
  const auto& frames = j.at("frames");
  for (size_t i = 0; i < frames.size(); ++i)
    text += (i ? ",\n    " : "\n    ") + frames[i].dump();
  text += "\n  ]\n}\n";
  write_bytes_atomic(path, text.data(), text.size());
}

void write_summary_json(const std::string& path, const nlohmann::json& summary) {
  const std::string text = summary.dump(2) + "\n";
  write_bytes_atomic(path, text.data(), text.size());
}

}  // namespace haptic
