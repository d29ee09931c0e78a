// The output writers of `haptic run` (SPEC §5) on a synthetic track: the synthetic hand posed
// and moved along a known path in front of the camera, a left copy mirrored beside it. Every
// file is written into a temporary folder and read back with an independent reader (our npz
// reader, nlohmann, tinygltf's loader, OpenCV's VideoCapture); writers that fail leave nothing.
// Set HAPTIC_OUTPUTS_KEEP=DIR to also get one overlay and one side-view frame as PNG files and
// copies of the .glb and .mp4 files there, to look at or to check with other tools.
#include "host/outputs/glb_writer.h"
#include "host/outputs/gltf.h"
#include "host/outputs/overlay_video.h"
#include "host/outputs/rasterizer.h"
#include "host/outputs/side_view.h"
#include "host/outputs/track_files.h"
#include "model/io/npz.h"
#include "model/mano/mano_model.h"
#include "model/mano/mirror.h"
#include "model/mano/synthetic_hand.h"
#include "model/ref/mano_ref.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>

namespace fs = std::filesystem;

namespace {

using haptic::TrackResult;

constexpr int kW = 320, kH = 240, kT = 12;
constexpr float kFps = 10.f;
constexpr int kInvalidFrame = 5;

// Rotation by angle |w| about w.
void rodrigues(const float w[3], float R[9]) {
  const double th = std::sqrt(double(w[0]) * w[0] + double(w[1]) * w[1] + double(w[2]) * w[2]);
  double k[3] = {0, 0, 1};
  if (th > 0) k[0] = w[0] / th, k[1] = w[1] / th, k[2] = w[2] / th;
  const double c = std::cos(th), s = std::sin(th), C = 1 - c;
  const double M[9] = {c + k[0] * k[0] * C,        k[0] * k[1] * C - k[2] * s, k[0] * k[2] * C + k[1] * s,
                       k[1] * k[0] * C + k[2] * s, c + k[1] * k[1] * C,        k[1] * k[2] * C - k[0] * s,
                       k[2] * k[0] * C - k[1] * s, k[2] * k[1] * C + k[0] * s, c + k[2] * k[2] * C};
  for (int i = 0; i < 9; ++i) R[i] = float(M[i]);
}

const haptic::ManoModel& hand_model() {
  static const haptic::ManoModel m =
      haptic::mano_from_arrays(haptic::make_synthetic_hand(3), "mano.", "synthetic hand");
  return m;
}

// The wrist path: left to right, a little up and down, away from the camera.
void path_at(int t, float out[3], bool left) {
  const float s = float(t) / (kT - 1);
  out[0] = (left ? -0.06f : 0.06f) + (-0.08f + 0.16f * s) * (left ? -1.f : 1.f);
  out[1] = 0.03f * std::sin(6.28f * s);
  out[2] = 0.55f + 0.35f * s;
}

TrackResult make_track(bool left) {
  const haptic::ManoModel& m = hand_model();
  const haptic::ref::ManoRef mano(m);
  const int J = m.J, K = m.num_out_joints();
  std::vector<float> R(size_t(kT) * J * 9), betas(size_t(kT) * 10);
  std::mt19937 rng(left ? 11 : 7);
  std::uniform_real_distribution<float> u(-1.f, 1.f);
  std::vector<float> beta0(10);
  for (float& b : beta0) b = 0.5f * u(rng);
  for (int t = 0; t < kT; ++t) {
    // Fingers (MANO +x) point up in the image (camera -y), palm (MANO -z) towards the camera,
    // then a slow turn about the image's vertical axis.
    float Rz[9], Ry[9];
    const float wz[3] = {0, 0, -1.5708f}, wy[3] = {0, 0.4f * std::sin(0.5f * t), 0};
    rodrigues(wz, Rz);
    rodrigues(wy, Ry);
    float* G = &R[size_t(t) * J * 9];
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) {
        G[i * 3 + j] = 0;
        for (int k = 0; k < 3; ++k) G[i * 3 + j] += Ry[i * 3 + k] * Rz[k * 3 + j];
      }
    for (int j = 1; j < J; ++j) {
      // Flexion towards the palm: about MANO's +y, growing and shrinking over time.
      const float w[3] = {0.05f * u(rng), 0.25f + 0.25f * std::sin(0.7f * t + j), 0.05f * u(rng)};
      rodrigues(w, &R[(size_t(t) * J + j) * 9]);
    }
    for (int k = 0; k < 10; ++k) betas[t * 10 + k] = beta0[k];
  }
  const haptic::ref::ManoOutput out = mano.forward(R.data(), betas.data(), kT);

  TrackResult tr;
  tr.id = left ? "left" : "right";
  tr.left = left;
  tr.frames = kT;
  tr.V = m.V;
  tr.K = K;
  tr.intr = {std::sqrt(float(kW * kW + kH * kH)), 0.f, kW / 2.f, kH / 2.f};
  tr.intr.fy = tr.intr.fx;
  tr.valid.assign(kT, 1);
  tr.valid[kInvalidFrame] = 0;
  tr.faces.assign(m.faces.begin(), m.faces.end());
  if (left) haptic::reverse_winding(tr.faces.data(), int64_t(tr.faces.size() / 3));
  for (int t = 0; t < kT; ++t) {
    std::vector<float> verts(out.vertices.begin() + size_t(t) * m.V * 3,
                             out.vertices.begin() + size_t(t + 1) * m.V * 3);
    std::vector<float> joints(out.joints.begin() + size_t(t) * K * 3,
                              out.joints.begin() + size_t(t + 1) * K * 3);
    if (left) haptic::mirror_points_x(verts), haptic::mirror_points_x(joints);
    // Place the wrist (joint 0) on the path.
    float p[3];
    path_at(t, p, left);
    const float d[3] = {p[0] - joints[0], p[1] - joints[1], p[2] - joints[2]};
    for (size_t i = 0; i < verts.size(); ++i) verts[i] += d[i % 3];
    for (size_t i = 0; i < joints.size(); ++i) joints[i] += d[i % 3];
    tr.vertices.insert(tr.vertices.end(), verts.begin(), verts.end());
    tr.joints.insert(tr.joints.end(), joints.begin(), joints.end());
    tr.transl.insert(tr.transl.end(), d, d + 3);
    tr.depth.push_back(d[2]);
    float x1 = 1e9f, y1 = 1e9f, x2 = -1e9f, y2 = -1e9f;
    for (int k = 0; k < K; ++k) {
      const float uu = tr.intr.fx * joints[k * 3] / joints[k * 3 + 2] + tr.intr.cx;
      const float vv = tr.intr.fx * joints[k * 3 + 1] / joints[k * 3 + 2] + tr.intr.cy;
      tr.keypoints_2d.push_back(uu);
      tr.keypoints_2d.push_back(vv);
      x1 = std::min(x1, uu), y1 = std::min(y1, vv), x2 = std::max(x2, uu), y2 = std::max(y2, vv);
    }
    tr.boxes.insert(tr.boxes.end(), {x1, y1, x2, y2});
    tr.pred_cam.insert(tr.pred_cam.end(), {0.9f + 0.01f * t, 0.1f, -0.05f});
    tr.global_orient.insert(tr.global_orient.end(), &R[size_t(t) * J * 9], &R[size_t(t) * J * 9 + 9]);
    tr.hand_pose.insert(tr.hand_pose.end(), &R[size_t(t) * J * 9 + 9], &R[size_t(t + 1) * J * 9]);
    tr.betas.insert(tr.betas.end(), &betas[t * 10], &betas[t * 10 + 10]);
  }
  return tr;
}

const TrackResult& right_track() {
  static const TrackResult t = make_track(false);
  return t;
}
const TrackResult& left_track() {
  static const TrackResult t = make_track(true);
  return t;
}

// A grey gradient as the "video".
cv::Mat background(int t) {
  cv::Mat m(kH, kW, CV_8UC3);
  for (int y = 0; y < kH; ++y)
    for (int x = 0; x < kW; ++x) m.at<cv::Vec3b>(y, x) = cv::Vec3b(uchar(60 + x / 8), uchar(70 + y / 6), uchar(80 + 3 * t));
  return m;
}

class TempDir {
 public:
  TempDir() {
    path_ = fs::temp_directory_path() /
            ("haptic_outputs_" + std::to_string(::getpid()) + "_" + std::to_string(counter_++));
    fs::create_directories(path_);
  }
  ~TempDir() { fs::remove_all(path_); }
  std::string file(const std::string& name) const { return (path_ / name).string(); }
  std::vector<std::string> entries() const {
    std::vector<std::string> e;
    for (auto& d : fs::directory_iterator(path_)) e.push_back(d.path().filename().string());
    std::sort(e.begin(), e.end());
    return e;
  }

 private:
  static inline int counter_ = 0;
  fs::path path_;
};

void keep(const std::string& file) {
  if (const char* dir = std::getenv("HAPTIC_OUTPUTS_KEEP"))
    fs::copy_file(file, fs::path(dir) / fs::path(file).filename(), fs::copy_options::overwrite_existing);
}

int count_frames(const std::string& path, cv::Size* size) {
  cv::VideoCapture cap(path, cv::CAP_FFMPEG);
  if (!cap.isOpened()) return -1;
  cv::Mat f;
  int n = 0;
  while (cap.read(f)) {
    if (n == 0 && size) *size = f.size();
    ++n;
  }
  return n;
}

TEST(Outputs, NpzHasTheSpecArrays) {
  TempDir dir;
  const TrackResult& tr = left_track();
  const std::string path = dir.file("left.npz");
  haptic::write_track_npz(path, tr);
  EXPECT_EQ(dir.entries(), std::vector<std::string>{"left.npz"});
  const haptic::ArrayMap a = haptic::read_npz(path);
  using haptic::DType;
  const int64_t T = kT, V = tr.V, K = tr.K, F = int64_t(tr.faces.size() / 3);
  struct Want {
    const char* name;
    DType dtype;
    std::vector<int64_t> shape;
    const std::vector<float>* values;
  };
  const std::vector<Want> want = {
      {"boxes", DType::F32, {T, 4}, &tr.boxes},
      {"global_orient", DType::F32, {T, 3, 3}, &tr.global_orient},
      {"hand_pose", DType::F32, {T, 15, 3, 3}, &tr.hand_pose},
      {"betas", DType::F32, {T, 10}, &tr.betas},
      {"pred_cam", DType::F32, {T, 3}, &tr.pred_cam},
      {"depth", DType::F32, {T}, &tr.depth},
      {"transl", DType::F32, {T, 3}, &tr.transl},
      {"joints", DType::F32, {T, K, 3}, &tr.joints},
      {"vertices", DType::F32, {T, V, 3}, &tr.vertices},
      {"keypoints_2d", DType::F32, {T, K, 2}, &tr.keypoints_2d},
      // No camera poses: the world frame is the camera frame, value for value (issue 18).
      {"world_joints", DType::F32, {T, K, 3}, &tr.joints},
      {"world_vertices", DType::F32, {T, V, 3}, &tr.vertices},
      {"world_transl", DType::F32, {T, 3}, &tr.transl},
  };
  EXPECT_EQ(a.size(), want.size() + 5);  // + valid, interpolated, faces, intrinsics, cam_T_world
  {
    const std::vector<float> poses = haptic::require(a, "cam_T_world", DType::F32, {T, 4, 4}, path).to_f32();
    for (int64_t i = 0; i < T * 16; ++i) EXPECT_EQ(poses[size_t(i)], (i % 16) % 5 == 0 ? 1.f : 0.f) << i;
  }
  for (const Want& w : want) {
    SCOPED_TRACE(w.name);
    const haptic::Array& x = haptic::require(a, w.name, w.dtype, w.shape, path);
    EXPECT_EQ(x.to_f32(), *w.values);
  }
  const haptic::Array& valid = haptic::require(a, "valid", DType::Bool, {T}, path);
  for (int t = 0; t < kT; ++t) EXPECT_EQ(valid.data<uint8_t>()[t], tr.valid[t]) << t;
  EXPECT_EQ(haptic::require(a, "faces", DType::I64, {F, 3}, path).to_i64(), tr.faces);
  EXPECT_EQ(haptic::require(a, "intrinsics", DType::F32, {4}, path).to_f32(),
            (std::vector<float>{tr.intr.fx, tr.intr.fy, tr.intr.cx, tr.intr.cy}));
  const auto strings = haptic::read_npz_strings(path);
  ASSERT_EQ(strings.count("side"), 1u);
  EXPECT_EQ(strings.at("side"), "left");
}

TEST(Outputs, JsonHasEveryFrame) {
  TempDir dir;
  const TrackResult& tr = right_track();
  const std::string path = dir.file("right.json");
  haptic::write_track_json(path, tr);
  std::ifstream in(path);
  const nlohmann::json j = nlohmann::json::parse(in);
  EXPECT_EQ(j.at("id"), "right");
  EXPECT_EQ(j.at("side"), "right");
  EXPECT_EQ(j.at("num_frames"), kT);
  EXPECT_EQ(j.at("faces").size(), tr.faces.size() / 3);
  EXPECT_EQ(j.at("faces")[7][1].get<int64_t>(), tr.faces[7 * 3 + 1]);
  EXPECT_FLOAT_EQ(j.at("intrinsics").at("fx").get<float>(), tr.intr.fx);
  const auto& frames = j.at("frames");
  ASSERT_EQ(frames.size(), size_t(kT));
  for (int t = 0; t < kT; ++t) {
    SCOPED_TRACE(t);
    const auto& f = frames[t];
    EXPECT_EQ(f.at("index"), t);
    EXPECT_EQ(f.at("valid").get<bool>(), tr.valid[t] != 0);
    EXPECT_EQ(f.at("box")[2].get<float>(), tr.boxes[t * 4 + 2]);
    EXPECT_FALSE(f.contains("vertices"));
    if (!tr.valid[t]) {
      EXPECT_TRUE(f.at("joints").is_null());
      continue;
    }
    ASSERT_EQ(f.at("joints").size(), size_t(tr.K));
    // Floats survive the text exactly.
    for (int k = 0; k < tr.K; ++k)
      for (int c = 0; c < 3; ++c)
        EXPECT_EQ(f.at("joints")[k][c].get<float>(), tr.joints[(size_t(t) * tr.K + k) * 3 + c]);
    EXPECT_EQ(f.at("keypoints_2d")[20][1].get<float>(), tr.keypoints_2d[(size_t(t) * tr.K + 20) * 2 + 1]);
    EXPECT_EQ(f.at("transl")[2].get<float>(), tr.transl[t * 3 + 2]);
    EXPECT_EQ(f.at("depth").get<float>(), tr.depth[t]);
    EXPECT_EQ(f.at("pred_cam")[0].get<float>(), tr.pred_cam[t * 3]);
    EXPECT_EQ(f.at("betas").size(), 10u);
    EXPECT_EQ(f.at("global_orient")[1][2].get<float>(), tr.global_orient[t * 9 + 5]);
    ASSERT_EQ(f.at("hand_pose").size(), 15u);
    EXPECT_EQ(f.at("hand_pose")[14][2][0].get<float>(), tr.hand_pose[(t * 15 + 14) * 9 + 6]);
  }
  // One line per frame keeps the file readable.
  std::ifstream lines(path);
  int n = 0;
  for (std::string l; std::getline(lines, l);) n += l.find("\"index\"") != std::string::npos;
  EXPECT_EQ(n, kT);

  const std::string with_v = dir.file("right_v.json");
  haptic::write_track_json(with_v, tr, /*include_vertices=*/true);
  std::ifstream in2(with_v);
  const nlohmann::json j2 = nlohmann::json::parse(in2);
  EXPECT_EQ(j2.at("frames")[0].at("vertices").size(), size_t(tr.V));

  const std::string summary = dir.file("summary.json");
  haptic::write_summary_json(summary, {{"frames", kT}, {"backend", "cpu"}});
  std::ifstream in3(summary);
  EXPECT_EQ(nlohmann::json::parse(in3).at("backend"), "cpu");
}

struct LoadedGlb {
  tinygltf::Model model;
  std::string err, warn;
  bool ok = false;
};

LoadedGlb load_glb(const std::string& path) {
  LoadedGlb g;
  tinygltf::TinyGLTF loader;
  g.ok = loader.LoadBinaryFromFile(&g.model, &g.err, &g.warn, path);
  return g;
}

template <class T>
const T* accessor_data(const tinygltf::Model& m, int accessor) {
  const auto& a = m.accessors.at(accessor);
  const auto& v = m.bufferViews.at(a.bufferView);
  return reinterpret_cast<const T*>(m.buffers.at(v.buffer).data.data() + v.byteOffset + a.byteOffset);
}

// Reproduces what a viewer shows at frame f: the node whose scale is 1 there, its base plus
// the targets weighted by the sampled weights.
void check_glb_animation(const tinygltf::Model& m, const TrackResult& tr, int expected_meshes) {
  ASSERT_EQ(m.animations.size(), 1u);
  const auto& anim = m.animations[0];
  ASSERT_EQ(int(m.meshes.size()), expected_meshes);
  ASSERT_EQ(anim.channels.size(), size_t(2 * expected_meshes));
  int targets = 0;
  for (const auto& mesh : m.meshes) targets += int(mesh.primitives.at(0).targets.size());
  int valid = 0;
  for (uint8_t v : tr.valid) valid += v;
  EXPECT_EQ(targets, valid);
  // STEP sampling: the last key at or before time.
  const auto sample = [&](const tinygltf::AnimationSampler& s, float time, int width) {
    const auto& in = m.accessors.at(s.input);
    const float* times = accessor_data<float>(m, s.input);
    const float* vals = accessor_data<float>(m, s.output);
    size_t k = 0;
    while (k + 1 < in.count && times[k + 1] <= time) ++k;
    return std::vector<float>(vals + k * width, vals + (k + 1) * width);
  };
  for (int f = 0; f < tr.frames; ++f) {
    SCOPED_TRACE("frame " + std::to_string(f));
    const float time = float(f) / kFps;
    int shown = 0;
    for (const auto& ch : anim.channels) {
      if (ch.target_path != "scale") continue;
      ASSERT_EQ(anim.samplers.at(ch.sampler).interpolation, "STEP");
      const std::vector<float> s = sample(anim.samplers.at(ch.sampler), time, 3);
      if (s[0] == 0.f) continue;
      ++shown;
      const int mesh_id = m.nodes.at(ch.target_node).mesh;
      const auto& prim = m.meshes.at(mesh_id).primitives.at(0);
      const int N = int(prim.targets.size());
      std::vector<float> w;
      for (const auto& wc : anim.channels)
        if (wc.target_path == "weights" && wc.target_node == ch.target_node)
          w = sample(anim.samplers.at(wc.sampler), time, N);
      ASSERT_EQ(int(w.size()), N);
      const float* base = accessor_data<float>(m, prim.attributes.at("POSITION"));
      double err = 0;
      for (int v = 0; v < tr.V; ++v)
        for (int c = 0; c < 3; ++c) {
          double p = base[v * 3 + c];
          for (int k = 0; k < N; ++k)
            if (w[k] != 0) p += w[k] * accessor_data<float>(m, prim.targets[k].at("POSITION"))[v * 3 + c];
          const float cam = tr.vertices[(size_t(f) * tr.V + v) * 3 + c];
          err = std::max(err, std::abs(p - (c == 0 ? cam : -cam)));
        }
      EXPECT_LT(err, 1e-6) << "glTF positions are camera space with y and z negated";
    }
    EXPECT_EQ(shown, tr.valid[f] ? 1 : 0);
  }
}

TEST(Outputs, GlbLoadsBackAnimated) {
  TempDir dir;
  const TrackResult& tr = left_track();
  const std::string path = dir.file("left.glb");
  haptic::write_track_glb(path, tr, kFps);
  keep(path);
  LoadedGlb g = load_glb(path);
  ASSERT_TRUE(g.ok) << g.err;
  EXPECT_EQ(g.err, "");
  EXPECT_EQ(g.warn, "");
  const tinygltf::Model& m = g.model;
  ASSERT_EQ(m.meshes.size(), 1u);
  const auto& prim = m.meshes[0].primitives.at(0);
  EXPECT_EQ(prim.mode, TINYGLTF_MODE_TRIANGLES);
  EXPECT_EQ(m.accessors.at(prim.attributes.at("POSITION")).count, size_t(tr.V));
  EXPECT_EQ(m.accessors.at(prim.attributes.at("NORMAL")).count, size_t(tr.V));
  EXPECT_EQ(m.accessors.at(prim.indices).count, tr.faces.size());
  EXPECT_EQ(m.meshes[0].weights.size(), prim.targets.size());
  EXPECT_EQ(m.cameras.size(), 1u);
  // Faces are written as given (the left track's are already reversed).
  const uint32_t* idx = accessor_data<uint32_t>(m, prim.indices);
  for (size_t i = 0; i < tr.faces.size(); ++i) ASSERT_EQ(int64_t(idx[i]), tr.faces[i]) << i;
  check_glb_animation(m, tr, 1);
  // Outward normals: on this closed surface the normal at the vertex farthest along +x
  // (glTF space) points along +x.
  const float* pos = accessor_data<float>(m, prim.attributes.at("POSITION"));
  const float* nrm = accessor_data<float>(m, prim.attributes.at("NORMAL"));
  int far = 0;
  for (int v = 0; v < tr.V; ++v)
    if (pos[v * 3] > pos[far * 3]) far = v;
  EXPECT_GT(nrm[far * 3], 0.5f);
}

TEST(Outputs, GlbSplitsLongTracksIntoChunks) {
  TempDir dir;
  const TrackResult& tr = right_track();
  const std::string path = dir.file("right.glb");
  haptic::write_track_glb(path, tr, kFps, {/*max_targets_per_mesh=*/4});
  keep(path);
  LoadedGlb g = load_glb(path);
  ASSERT_TRUE(g.ok) << g.err;
  EXPECT_EQ(g.warn, "");
  // 11 valid frames in chunks of 4.
  check_glb_animation(g.model, tr, 3);
}

TEST(Outputs, VideosReopenWithTheRightFrames) {
  TempDir dir;
  const std::vector<TrackResult> tracks = {right_track(), left_track()};
  int t = 0;
  const haptic::FrameSource src = [&](cv::Mat& bgr) {
    if (t >= kT) return false;
    bgr = background(t++);
    return true;
  };
  const std::string overlay = dir.file("overlay.mp4");
  EXPECT_EQ(haptic::write_overlay_video(overlay, src, tracks, kFps), kT);
  cv::Size size;
  EXPECT_EQ(count_frames(overlay, &size), kT);
  EXPECT_EQ(size, cv::Size(kW, kH));

  const std::string side = dir.file("right_side.mp4");
  haptic::write_side_video(side, tracks[0], 400, 300, kFps);
  EXPECT_EQ(count_frames(side, &size), kT);
  EXPECT_EQ(size, cv::Size(400, 300));
  EXPECT_EQ(dir.entries(), (std::vector<std::string>{"overlay.mp4", "right_side.mp4"}));
  keep(overlay);
  keep(side);
}

TEST(Outputs, OddFrameSizesLoseOneRowOrColumn) {
  TempDir dir;
  const std::string side = dir.file("odd_side.mp4");
  haptic::write_side_video(side, right_track(), 201, 151, kFps);
  cv::Size size;
  EXPECT_EQ(count_frames(side, &size), kT);
  EXPECT_EQ(size, cv::Size(200, 150));
}

TEST(Outputs, FailingWritersLeaveNothing) {
  TempDir dir;
  const std::string missing = dir.file("no_such_folder");
  const TrackResult& tr = right_track();
  EXPECT_THROW(haptic::write_track_npz(missing + "/r.npz", tr), haptic::InputError);
  EXPECT_THROW(haptic::write_track_json(missing + "/r.json", tr), haptic::InputError);
  EXPECT_THROW(haptic::write_summary_json(missing + "/summary.json", {}), haptic::InputError);
  EXPECT_THROW(haptic::write_track_glb(missing + "/r.glb", tr, kFps), haptic::InputError);
  EXPECT_THROW(haptic::write_side_video(missing + "/r_side.mp4", tr, 64, 48, kFps), haptic::InputError);
  int t = 0;
  const haptic::FrameSource src = [&](cv::Mat& bgr) {
    if (t >= kT) return false;
    bgr = background(t++);
    return true;
  };
  EXPECT_THROW(haptic::write_overlay_video(missing + "/overlay.mp4", src, {tr}, kFps), haptic::InputError);
  EXPECT_FALSE(fs::exists(missing));
  EXPECT_TRUE(dir.entries().empty());

  // Failures part-way: a video shorter than the tracks, a frame of another size; and bad
  // arguments. The folder exists, yet nothing may appear in it.
  t = 2;
  EXPECT_THROW(haptic::write_overlay_video(dir.file("overlay.mp4"), src, {tr}, kFps), haptic::InputError);
  t = 0;
  const haptic::FrameSource resized = [&](cv::Mat& bgr) {
    if (t >= kT) return false;
    bgr = background(t++);
    if (t == 4) cv::resize(bgr, bgr, cv::Size(kW / 2, kH / 2));
    return true;
  };
  EXPECT_THROW(haptic::write_overlay_video(dir.file("overlay.mp4"), resized, {tr}, kFps), haptic::InputError);
  EXPECT_THROW(haptic::write_track_glb(dir.file("r.glb"), tr, 0.f), haptic::InputError);
  EXPECT_THROW(haptic::write_side_video(dir.file("r_side.mp4"), tr, 64, 48, -1.f), haptic::InputError);
  TrackResult none = tr;
  none.valid.assign(kT, 0);
  EXPECT_THROW(haptic::write_track_glb(dir.file("none.glb"), none, kFps), haptic::InputError);
  TrackResult broken = tr;
  broken.joints.pop_back();
  EXPECT_THROW(haptic::write_track_npz(dir.file("broken.npz"), broken), std::invalid_argument);
  EXPECT_THROW(haptic::write_track_json(dir.file("broken.json"), broken), std::invalid_argument);
  EXPECT_TRUE(dir.entries().empty());
}

TEST(Rasterizer, TriangleLandsOnItsProjection) {
  // A triangle at depth 2 whose vertices project to known pixels with f = 100, c = (50, 40):
  // X = (u - cx) Z / f.
  haptic::Rasterizer r(100, 80);
  const float Z = 2.f;
  const auto back = [&](float u, float v) { return std::array<float, 3>{(u - 50) * Z / 100, (v - 40) * Z / 100, Z}; };
  std::vector<float> xyz;
  for (auto p : {back(20, 10), back(80, 10), back(20, 70)}) xyz.insert(xyz.end(), p.begin(), p.end());
  const int64_t face[3] = {0, 1, 2};
  const haptic::Projection proj{false, 100, 50, 40};
  r.draw_mesh(xyz.data(), 3, face, 1, proj, {0, 0, 200});
  EXPECT_TRUE(r.covered(21, 11));
  EXPECT_TRUE(r.covered(45, 30));
  EXPECT_TRUE(r.covered(20, 69));
  EXPECT_FALSE(r.covered(19, 30));   // left of the left edge
  EXPECT_FALSE(r.covered(60, 50));   // beyond the hypotenuse u + v = 90
  EXPECT_FALSE(r.covered(50, 9));    // above the top edge
  EXPECT_NEAR(r.depth_at(45, 30), Z, 1e-5);
  // Facing the viewer at the centre: full light, no other channel touched.
  const cv::Vec3f c = r.color_at(50, 40 - 10);
  EXPECT_EQ(c[0], 0.f);
  EXPECT_GT(c[2], 200 * (haptic::Rasterizer::kAmbient + 0.95f * haptic::Rasterizer::kDiffuse));
  cv::Mat img(80, 100, CV_8UC3, cv::Scalar(0, 0, 0));
  r.composite(img, 1.f);
  EXPECT_GT(img.at<cv::Vec3b>(30, 45)[2], 150);
  EXPECT_EQ(img.at<cv::Vec3b>(50, 60), cv::Vec3b(0, 0, 0));
}

TEST(Rasterizer, NearerTriangleWinsInEitherOrder) {
  const haptic::Projection proj{false, 100, 50, 50};
  // Two screen-filling triangles over the centre, a tilted one at depth ~1.1..1.3 and a flat
  // one at 1.2: they cross, so each wins on its own side of the crossing line (near u = 54).
  const std::vector<float> flat = {-1.2f, -1.2f, 1.2f, 1.2f, -1.2f, 1.2f, 0.f, 1.2f, 1.2f};
  std::vector<float> tilted;
  for (auto [u, v] : std::vector<std::pair<float, float>>{{-50, -50}, {150, -50}, {50, 150}}) {
    const float Z = 1.2f + 0.1f * (u - 50) / 100;
    tilted.insert(tilted.end(), {(u - 50) * Z / 100, (v - 50) * Z / 100, Z});
  }
  const int64_t face[3] = {0, 1, 2};
  for (int order = 0; order < 2; ++order) {
    haptic::Rasterizer r(100, 100);
    const cv::Vec3f red(0, 0, 255), green(0, 255, 0);
    if (order == 0) {
      r.draw_mesh(flat.data(), 3, face, 1, proj, red);
      r.draw_mesh(tilted.data(), 3, face, 1, proj, green);
    } else {
      r.draw_mesh(tilted.data(), 3, face, 1, proj, green);
      r.draw_mesh(flat.data(), 3, face, 1, proj, red);
    }
    SCOPED_TRACE(order);
    // Left of the crossing the tilted one is nearer (Z < 1.2), right of it the flat one.
    EXPECT_GT(r.color_at(30, 50)[1], 0.f);
    EXPECT_EQ(r.color_at(30, 50)[2], 0.f);
    EXPECT_GT(r.color_at(70, 50)[2], 0.f);
    EXPECT_EQ(r.color_at(70, 50)[1], 0.f);
    // The exact depth: where the pixel's ray meets the tilted triangle's plane.
    const auto ray_plane_z = [&](double u, double v) {
      const double* p = nullptr;
      double P[3][3];
      for (int i = 0; i < 3; ++i)
        for (int k = 0; k < 3; ++k) P[i][k] = tilted[i * 3 + k];
      p = P[0];
      const double e1[3] = {P[1][0] - p[0], P[1][1] - p[1], P[1][2] - p[2]};
      const double e2[3] = {P[2][0] - p[0], P[2][1] - p[1], P[2][2] - p[2]};
      const double n[3] = {e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2],
                           e1[0] * e2[1] - e1[1] * e2[0]};
      const double d[3] = {(u - 50) / 100, (v - 50) / 100, 1};
      return (n[0] * p[0] + n[1] * p[1] + n[2] * p[2]) / (n[0] * d[0] + n[1] * d[1] + n[2] * d[2]);
    };
    EXPECT_NEAR(r.depth_at(30, 50), ray_plane_z(30, 50), 1e-5);
    EXPECT_LT(r.depth_at(30, 50), 1.2f);
    EXPECT_NEAR(r.depth_at(70, 50), 1.2f, 1e-5);
  }
}

TEST(Rasterizer, BehindTheCameraIsCulled) {
  haptic::Rasterizer r(50, 50);
  const std::vector<float> xyz = {-1, -1, 1, 1, -1, 1, 0, 1, -0.5f};
  const int64_t face[3] = {0, 1, 2};
  r.draw_mesh(xyz.data(), 3, face, 1, {false, 50, 25, 25}, {255, 255, 255});
  for (int y = 0; y < 50; ++y)
    for (int x = 0; x < 50; ++x) ASSERT_FALSE(r.covered(x, y));
}

// Where the hand's pixels are in an overlay frame: they cover its 2D keypoints.
TEST(Outputs, OverlayDrawsTheHandWhereItProjects) {
  const std::vector<TrackResult> tracks = {right_track(), left_track()};
  const int t = 2;
  cv::Mat frame = background(t), plain = frame.clone();
  haptic::draw_overlay_frame(frame, tracks, t);
  cv::Mat diff;
  cv::absdiff(frame, plain, diff);
  cv::cvtColor(diff, diff, cv::COLOR_BGR2GRAY);
  for (const TrackResult& tr : tracks) {
    // The palm centre (between wrist and middle finger base) is covered by the hand.
    const float* k = &tr.keypoints_2d[size_t(t) * tr.K * 2];
    const int u = int(std::lround(0.5f * (k[0] + k[9 * 2]))), v = int(std::lround(0.5f * (k[1] + k[9 * 2 + 1])));
    EXPECT_GT(diff.at<uchar>(v, u), 10) << tr.id;
  }
  EXPECT_EQ(diff.at<uchar>(2, 2), 0);  // a corner far from both hands
  const double frac = cv::countNonZero(diff) / double(kW * kH);
  EXPECT_GT(frac, 0.02);
  EXPECT_LT(frac, 0.5);
  // An invalid frame draws nothing.
  cv::Mat f5 = background(kInvalidFrame), p5 = f5.clone();
  std::vector<TrackResult> only_right = {right_track()};
  haptic::draw_overlay_frame(f5, only_right, kInvalidFrame);
  EXPECT_EQ(cv::norm(f5, p5, cv::NORM_INF), 0.0);

  if (const char* out = std::getenv("HAPTIC_OUTPUTS_KEEP")) {
    cv::imwrite(std::string(out) + "/overlay_frame.png", frame);
    const haptic::SideViewCamera cam = haptic::SideViewCamera::fit(tracks[0], 480, 360);
    cv::imwrite(std::string(out) + "/side_frame.png", haptic::render_side_frame(tracks[0], cam, kT - 1, 480, 360));
    // A bigger overlay for looking at: the same tracks at 4x the focal length and frame.
    std::vector<TrackResult> big = tracks;
    for (auto& tr : big) tr.intr = {tr.intr.fx * 4, tr.intr.fy * 4, tr.intr.cx * 4, tr.intr.cy * 4};
    cv::Mat large;
    cv::resize(plain, large, cv::Size(kW * 4, kH * 4));
    haptic::draw_overlay_frame(large, big, t);
    cv::imwrite(std::string(out) + "/overlay_frame_large.png", large);
  }
}

TEST(Outputs, SideViewShowsTheTrajectory) {
  const TrackResult& tr = right_track();
  const int W = 480, H = 360;
  const haptic::SideViewCamera cam = haptic::SideViewCamera::fit(tr, W, H);
  const cv::Mat img = haptic::render_side_frame(tr, cam, kT - 1, W, H);
  ASSERT_EQ(img.size(), cv::Size(W, H));
  // Red pixels along the wrist path: at each wrist position, a red pixel nearby.
  int red_near = 0;
  for (int f = 0; f < kT; ++f) {
    if (!tr.valid[f]) continue;
    const cv::Point2f p = cam.project(&tr.joints[size_t(f) * tr.K * 3]);
    bool found = false;
    for (int dy = -2; dy <= 2 && !found; ++dy)
      for (int dx = -2; dx <= 2 && !found; ++dx) {
        const cv::Vec3b c = img.at<cv::Vec3b>(int(p.y) + dy, int(p.x) + dx);
        found = c[2] > 200 && c[1] < 80 && c[0] < 80;
      }
    red_near += found;
  }
  EXPECT_EQ(red_near, kT - 1);
  // The whole path fits in the view, and the depth range spans most of the width.
  const cv::Point2f a = cam.project(&tr.joints[0]);
  const cv::Point2f b = cam.project(&tr.joints[size_t(kT - 1) * tr.K * 3]);
  EXPECT_GT(b.x - a.x, 0.3f * W) << "depth grows to the right";
  for (int f = 0; f < kT; ++f)
    for (int v = 0; v < tr.V; v += 37) {
      const cv::Point2f p = cam.project(&tr.vertices[(size_t(f) * tr.V + v) * 3]);
      EXPECT_TRUE(p.x >= 0 && p.x < W && p.y >= 0 && p.y < H) << f << " " << v;
    }
  // Frame 0: no trajectory yet beyond the first dot, and the hand mesh drawn.
  const cv::Mat first = haptic::render_side_frame(tr, cam, 0, W, H);
  cv::Mat mask;
  cv::inRange(first, cv::Scalar(0, 0, 200), cv::Scalar(80, 80, 255), mask);
  EXPECT_LT(cv::countNonZero(mask), 200);
}

}  // namespace

// Issue 15: frames whose box was filled in are flagged in the files and drawn differently.
TEST(Outputs, InterpolatedFramesAreFlaggedAndDrawnGrey) {
  TempDir dir;
  TrackResult tr = right_track();
  tr.interpolated.assign(size_t(tr.frames), 0);
  const int t = 2;
  tr.interpolated[t] = 1;
  haptic::write_track_npz(dir.file("right.npz"), tr);
  const haptic::ArrayMap a = haptic::read_npz(dir.file("right.npz"));
  ASSERT_TRUE(a.count("interpolated"));
  EXPECT_EQ(a.at("interpolated").dtype, haptic::DType::Bool);
  const std::vector<float> flags = a.at("interpolated").to_f32();
  for (int f = 0; f < tr.frames; ++f) EXPECT_EQ(flags[size_t(f)], f == t ? 1.f : 0.f) << f;
  haptic::write_track_json(dir.file("right.json"), tr);
  const nlohmann::json j = nlohmann::json::parse(std::ifstream(dir.file("right.json")));
  EXPECT_TRUE(j["frames"][t]["interpolated"].get<bool>());
  EXPECT_FALSE(j["frames"][t + 1]["interpolated"].get<bool>());

  // The same mesh drawn as observed and as interpolated: the hand's pixels differ, and the
  // interpolated colour is nearer grey (its channels closer together).
  TrackResult observed = tr;
  observed.interpolated[t] = 0;
  cv::Mat a_img = background(t), b_img = a_img.clone();
  haptic::draw_overlay_frame(a_img, {observed}, t);
  haptic::draw_overlay_frame(b_img, {tr}, t);
  const float* k = &tr.keypoints_2d[size_t(t) * tr.K * 2];
  const int u = int(std::lround(0.5f * (k[0] + k[9 * 2]))), v = int(std::lround(0.5f * (k[1] + k[9 * 2 + 1])));
  const cv::Vec3b pa = a_img.at<cv::Vec3b>(v, u), pb = b_img.at<cv::Vec3b>(v, u);
  EXPECT_GT(cv::norm(cv::Vec3d(pa) - cv::Vec3d(pb)), 10.0);
  const auto spread = [](cv::Vec3b p) { return std::max({p[0], p[1], p[2]}) - std::min({p[0], p[1], p[2]}); };
  EXPECT_LT(spread(pb), spread(pa));
}

TEST(Outputs, OverlaySizeBoundsTheLongSide) {
  EXPECT_EQ(haptic::overlay_size(3840, 2160, 1280), cv::Size(1280, 720));
  EXPECT_EQ(haptic::overlay_size(2160, 3840, 1280), cv::Size(720, 1280));
  EXPECT_EQ(haptic::overlay_size(640, 480, 1280), cv::Size(640, 480));  // never enlarged
  EXPECT_EQ(haptic::overlay_size(3840, 2160, 0), cv::Size(3840, 2160));
  EXPECT_EQ(haptic::overlay_size(4000, 3, 1280), cv::Size(1280, 2));
}

// Drawing on the scaled frame with the scaled projection puts the hand where drawing at full
// size and then scaling does: the two masks of covered pixels agree up to their edges. Bound:
// edge pixels differ by the two rasterisations' half-pixel offsets, a band of about one pixel
// around the hand, far below 1.5 % of the frame (the hand covers 2 to 50 %, see above).
TEST(Outputs, BoundedOverlayMatchesTheFullSizeOne) {
  const std::vector<TrackResult> tracks = {right_track(), left_track()};
  const int t = 3;
  cv::Mat full = background(t), plain = full.clone();
  haptic::draw_overlay_frame(full, tracks, t);
  cv::Mat full_small, plain_small;
  cv::resize(full, full_small, {kW / 2, kH / 2}, 0, 0, cv::INTER_AREA);
  cv::resize(plain, plain_small, {kW / 2, kH / 2}, 0, 0, cv::INTER_AREA);
  cv::Mat drawn = plain_small.clone();
  haptic::Rasterizer r(drawn.cols, drawn.rows);
  std::vector<haptic::OverlayHand> hands = haptic::overlay_hands(tracks, t);
  haptic::draw_hands(r, drawn, hands, {kW, kH});
  cv::Mat d1, d2, m1, m2, x;
  cv::absdiff(full_small, plain_small, d1);
  cv::absdiff(drawn, plain_small, d2);
  cv::cvtColor(d1, d1, cv::COLOR_BGR2GRAY);
  cv::cvtColor(d2, d2, cv::COLOR_BGR2GRAY);
  cv::threshold(d1, m1, 20, 255, cv::THRESH_BINARY);
  cv::threshold(d2, m2, 20, 255, cv::THRESH_BINARY);
  cv::bitwise_xor(m1, m2, x);
  EXPECT_GT(cv::countNonZero(m2), 0.02 * m2.total());
  EXPECT_LT(cv::countNonZero(x), 0.015 * x.total());
}

// overlay.mp4's note on interpolated frames fits a narrow (portrait) frame: the font shrinks
// and the text stays inside, instead of running off the right edge (issue 24).
TEST(Outputs, InterpolatedNoteFitsANarrowFrame) {
  const std::vector<int64_t> no_faces;
  haptic::OverlayHand h;
  h.faces = &no_faces;  // no mesh: only the note is drawn
  h.intr = {500, 500, 180, 320};
  h.interpolated = true;
  for (const cv::Size size : {cv::Size(360, 640), cv::Size(1280, 720)}) {
    cv::Mat bgr(size, CV_8UC3, cv::Scalar::all(0));
    haptic::Rasterizer r(bgr.cols, bgr.rows);
    haptic::draw_hands(r, bgr, {h}, bgr.size());
    EXPECT_GT(cv::countNonZero(bgr.reshape(1)), 100) << size << ": the note is drawn";
    EXPECT_EQ(cv::countNonZero(bgr.colRange(bgr.cols - 3, bgr.cols).reshape(1)), 0)
        << size << ": the note runs off the right edge";
  }
}
