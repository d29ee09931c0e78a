#include "host/demo_scene.h"

#include "host/outputs/rasterizer.h"
#include "host/outputs/video_file.h"
#include "model/io/atomic_file.h"
#include "model/io/npz.h"
#include "model/io/random_weights.h"
#include "model/mano/mirror.h"
#include "model/mano/synthetic_hand.h"
#include "model/ref/mano_ref.h"

#include <Eigen/Geometry>
#include <nlohmann/json.hpp>

#include <cmath>
#include <filesystem>

namespace haptic {

namespace fs = std::filesystem;

namespace {

constexpr int kW = 320, kH = 240;
constexpr double kPi = 3.14159265358979323846;

// Fingers of the synthetic hand point along +x with the palm facing -z: turned so the fingers
// point up in the image and the palm faces the camera.
Eigen::Matrix3d upright() {
  return (Eigen::AngleAxisd(-kPi / 2, Eigen::Vector3d::UnitZ()) *
          Eigen::AngleAxisd(kPi, Eigen::Vector3d::UnitX())).toRotationMatrix();
}

// Pose of frame t of track k: a slow turn of the wrist and fingers that close and open.
std::vector<float> pose(int J, int t, int frames, int k) {
  std::vector<float> R(size_t(J) * 9);
  const double phase = 2 * kPi * t / std::max(frames - 1, 1);
  for (int j = 0; j < J; ++j) {
    Eigen::Matrix3d r;
    if (j == 0)
      r = Eigen::AngleAxisd(0.35 * std::sin(phase + k), Eigen::Vector3d::UnitY()).toRotationMatrix() *
          upright();
    else
      r = Eigen::AngleAxisd(0.45 * (1 - std::cos(phase)) * (j % 3 == 0 ? 0.6 : 1.0),
                            Eigen::Vector3d::UnitY()).toRotationMatrix();
    for (int e = 0; e < 9; ++e) R[size_t(j) * 9 + e] = float(r(e / 3, e % 3));
  }
  return R;
}

// The wrist's path in metres, camera space: the right hand drifts left to right and closer,
// the left hand rises.
Eigen::Vector3f path(int k, int t, int frames) {
  const float u = float(t) / float(std::max(frames - 1, 1));
  if (k == 0) return {-0.16f + 0.08f * u, 0.12f - 0.03f * u, 0.95f - 0.2f * u};
  return {0.15f - 0.03f * u, 0.14f - 0.08f * u, 0.85f + 0.1f * u};
}

cv::Mat wall(int t) {
  cv::Mat bgr(kH, kW, CV_8UC3);
  for (int y = 0; y < kH; ++y)
    for (int x = 0; x < kW; ++x) {
      const bool check = ((x + t) / 20 + y / 20) % 2 == 0;
      bgr.at<cv::Vec3b>(y, x) = cv::Vec3b(uchar(90 + y / 4 + (check ? 30 : 0)), uchar(110 + (check ? 25 : 0)),
                                          uchar(140 + x / 8));
    }
  return bgr;
}

}  // namespace

Weights demo_weights(const ManoModel& hand, uint64_t seed) {
  ModelConfig c;
  c.vit.embed_dim = 64;
  c.vit.depth = 2;
  c.vit.num_heads = 4;
  c.vit.mlp_dim = 256;
  c.dec.dim = 128;
  c.dec.depth = 2;
  c.dec.heads = 4;
  c.dec.dim_head = 32;
  c.dec.mlp_dim = 256;
  c.dec.context_dim = 64;
  c.validate();
  Weights w = random_weights(c, seed);
  for (const char* head : {"decpose", "decshape", "deccam", "decaux"})
    for (const char* part : {".weight", ".bias"}) {
      Array& a = w.tensors.at(std::string("mano_head.") + head + part);
      for (int64_t i = 0; i < a.numel(); ++i) a.data<float>()[i] *= 0.01f;
    }
  const Eigen::Matrix3d up = upright();
  std::vector<float> pose6d;
  for (int j = 0; j < c.dec.npose / 6; ++j) {
    const Eigen::Matrix3d r = j == 0 ? up : Eigen::Matrix3d::Identity();
    for (int col = 0; col < 2; ++col)
      for (int row = 0; row < 3; ++row) pose6d.push_back(float(r(row, col)));
  }
  w.tensors["mano_head.init_hand_pose"] = Array::f32({1, c.dec.npose}, pose6d);
  w.tensors["mano_head.init_betas"] = Array::f32({1, c.dec.nbetas}, std::vector<float>(size_t(c.dec.nbetas), 0.f));
  // A ~0.2 m hand filling a third of its crop (crops are 3× the box), centred on it.
  w.tensors["mano_head.init_cam"] = Array::f32({1, 3}, {3.3f, 0.f, 0.09f});
  w.tensors["mano_head.init_aux"] = Array::f32({1, 1}, {0.f});
  // The frame encoding the official model stores: sin and cos halves, float32.
  const int D = c.dec.dim, L = c.dec.pos_table_len;
  std::vector<float> pe(size_t(L) * D);
  for (int t = 0; t < L; ++t)
    for (int j = 0; j < D / 2; ++j) {
      const float om = std::pow(10000.f, -float(j) / float(D / 2));
      pe[size_t(t) * D + j] = std::sin(float(t) * om);
      pe[size_t(t) * D + D / 2 + j] = std::cos(float(t) * om);
    }
  w.tensors["mano_head.transformer.transformer.pos_enc_f.pos_table"] = Array::f32({1, L, D}, pe);
  for (auto& [k, a] : hand.to_arrays("mano.")) w.tensors[k] = a;
  w.source = "demo weights (random, seed " + std::to_string(seed) + ")";
  return w;
}

DemoScene make_demo_scene(const std::string& dir, uint64_t seed, int frames, const DemoCameraPath* camera) {
  fs::create_directories(dir);
  DemoScene s;
  s.frames = frames;
  s.video = (fs::path(dir) / "demo_input.mp4").string();
  s.boxes = (fs::path(dir) / "demo_boxes.json").string();
  s.weights = (fs::path(dir) / "demo_weights.safetensors").string();
  s.truth = (fs::path(dir) / "demo_truth").string();
  fs::create_directories(s.truth);

  const ManoModel hand = mano_from_arrays(make_synthetic_hand(seed), "mano.", "synthetic hand");
  const ref::ManoRef mano(hand);
  const float f = std::sqrt(float(kW * kW + kH * kH));
  Projection proj{false, f, kW / 2.f, kH / 2.f};
  std::vector<int64_t> faces(hand.faces.begin(), hand.faces.end());
  const std::vector<int64_t> faces_left = reversed_winding(faces);
  const int K = hand.num_out_joints();

  nlohmann::json tracks = nlohmann::json::array();
  std::vector<std::vector<float>> truth(2);
  std::vector<nlohmann::json> boxes(2, nlohmann::json::array());
  Mp4Writer video(s.video, cv::Size(kW, kH), 12.0);
  Rasterizer rast(kW, kH);
  std::vector<float> betas(size_t(hand.nb), 0.f);
  s.intrinsics = {f, f, kW / 2.f, kH / 2.f};
  s.hand_boxes.assign(size_t(frames), {});
  for (int t = 0; t < frames; ++t) {
    s.cam_T_world.push_back(camera ? demo_camera_pose(*camera, t, frames) : Eigen::Matrix4d::Identity());
    cv::Mat bgr = camera ? render_demo_wall(*camera, s.cam_T_world.back(), proj, kW, kH) : wall(t);
    rast.clear();
    for (int k = 0; k < 2; ++k) {
      const auto R = pose(hand.J, t, frames, k);
      auto out = mano.forward(R.data(), betas.data(), 1);
      // The left hand is the right one mirrored; then the wrist (joint 0) follows the path.
      if (k == 1) {
        mirror_points_x(out.vertices);
        mirror_points_x(out.joints);
      }
      const Eigen::Vector3f p = camera ? Eigen::Vector3f(path(k, t, frames) * float(camera->hand_distance))
                                       : path(k, t, frames);
      const float* wrist = out.joints.data();
      const float d[3] = {p.x() - wrist[0], p.y() - wrist[1], p.z() - wrist[2]};
      for (size_t i = 0; i < out.vertices.size(); ++i) out.vertices[i] += d[i % 3];
      for (size_t i = 0; i < out.joints.size(); ++i) out.joints[i] += d[i % 3];
      rast.draw_mesh(out.vertices.data(), hand.V, k == 1 ? faces_left.data() : faces.data(),
                     hand.F, proj, k == 0 ? cv::Vec3f(120, 170, 230) : cv::Vec3f(150, 200, 150));
      truth[size_t(k)].insert(truth[size_t(k)].end(), out.joints.begin(), out.joints.end());
      float x1 = 1e9f, y1 = 1e9f, x2 = -1e9f, y2 = -1e9f;
      for (int v = 0; v < hand.V; ++v) {
        const float* q = &out.vertices[size_t(v) * 3];
        const float u = f * q[0] / q[2] + proj.cx, w = f * q[1] / q[2] + proj.cy;
        x1 = std::min(x1, u), x2 = std::max(x2, u), y1 = std::min(y1, w), y2 = std::max(y2, w);
      }
      const Box b{std::max(x1, 0.f), std::max(y1, 0.f), std::min(x2, float(kW - 1)), std::min(y2, float(kH - 1))};
      boxes[size_t(k)].push_back({b.x1, b.y1, b.x2, b.y2});
      s.hand_boxes[size_t(t)].push_back(b);
    }
    rast.composite(bgr, 1.f);
    video.write(bgr);
  }
  video.finish();
  const char* ids[2] = {"right", "left"};
  for (int k = 0; k < 2; ++k) {
    tracks.push_back({{"id", ids[k]}, {"side", ids[k]}, {"boxes", boxes[size_t(k)]}});
    ArrayMap gt;
    gt["joints"] = Array::f32({frames, K, 3}, truth[size_t(k)]);
    gt["valid"] = Array::boolean({frames}, std::vector<bool>(size_t(frames), true));
    write_npz((fs::path(s.truth) / (std::string(ids[k]) + ".npz")).string(), gt);
  }
  const nlohmann::json bj = {{"tracks", tracks},
                             {"intrinsics", {{"fx", f}, {"fy", f}, {"cx", kW / 2.f}, {"cy", kH / 2.f}}}};
  const std::string text = bj.dump(1);
  write_bytes_atomic(s.boxes, text.data(), text.size());
  if (camera) {
    s.poses = (fs::path(dir) / "camera_poses.json").string();
    // One pose per line, so the file reads as a list of frames.
    std::string pt = "[\n";
    for (size_t i = 0; i < s.cam_T_world.size(); ++i) {
      const Eigen::Matrix4d& T = s.cam_T_world[i];
      nlohmann::json rows = nlohmann::json::array();
      for (int r = 0; r < 4; ++r) rows.push_back({T(r, 0), T(r, 1), T(r, 2), T(r, 3)});
      pt += " " + rows.dump() + (i + 1 < s.cam_T_world.size() ? ",\n" : "\n");
    }
    pt += "]\n";
    write_bytes_atomic(s.poses, pt.data(), pt.size());
  }
  save_weights(s.weights, demo_weights(hand, seed), DType::F32);
  return s;
}

}  // namespace haptic
