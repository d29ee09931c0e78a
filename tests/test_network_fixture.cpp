// Both backends (CPU reference path and Vulkan) against the official implementation's outputs
// on the tiny model (../shared/fixtures/tiny_io.npz): the video window (1×8), image mode (1×1)
// and two clips of four, with MANO on the checkpoint's hand model, plus the recorded
// intermediates (CPU path, through its taps). The checkpoint is turned into safetensors at test time
// by tests/py/ckpt_to_safetensors.py (torch.load), then read by the engine's load_weights.
//
// Tolerance (fixtures README): max(50 × noise__<key>, 1e-5 × max|ref|) against <key>__f64, or
// the float32 <key> where there is no float64 copy. The dbg_* intermediates have no recorded
// noise floor; they are checked at 1e-4 × max|ref|, 100× the float32 noise of the outputs
// (≤ 1e-6 relative), which still catches every mistake listed in the README (≥ 170× noise).
#include "model/io/npz.h"
#include "model/io/weights.h"
#include "model/network.h"
#include "model/ref/network_ref.h"
#include "tests/testutil.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <unistd.h>

namespace haptic {
namespace {

namespace fs = std::filesystem;

struct Shared {
  std::unique_ptr<Weights> weights;
  std::optional<ManoModel> mano;
  std::unique_ptr<ref::RefNetwork> net;
  ArrayMap io;
  std::string skip;  // reason, when the test cannot run here
};

// Converts tiny.ckpt once per process and loads it.
Shared& shared() {
  static Shared s = [] {
    Shared r;
    const std::string ckpt = test::fixture("tiny.ckpt"), io = test::fixture("tiny_io.npz");
    if (ckpt.empty() || io.empty())  // part of the repository: missing is a failure
      throw std::runtime_error("fixtures tiny.ckpt / tiny_io.npz missing from HAPTIC_FIXTURES "
                               "(tests/fixtures is assembled by CMake's configure step)");
    const char* src = std::getenv("HAPTIC_SOURCE");
    const fs::path root = src && *src ? fs::path(src) : fs::path(__FILE__).parent_path().parent_path();
    const std::string tool = (root / "tests/py/ckpt_to_safetensors.py").string();
    if (std::system("/usr/bin/python3 -c 'import torch, numpy' >/dev/null 2>&1") != 0) {
      r.skip = "/usr/bin/python3 has no torch (Debian python3-torch) to read tiny.ckpt";
      return r;
    }
    const fs::path out = fs::temp_directory_path() /
                         ("haptic_tiny_ref_" + std::to_string(::getpid()) + ".safetensors");
    const std::string cmd = "/usr/bin/python3 '" + tool + "' '" + ckpt + "' '" + out.string() + "'";
    if (std::system(cmd.c_str()) != 0) throw std::runtime_error("failed: " + cmd);
    Weights w = load_weights(out.string());
    fs::remove(out);
    r.net = std::make_unique<ref::RefNetwork>(w);
    r.mano = mano_from_weights(w);
    r.weights = std::make_unique<Weights>(std::move(w));
    r.io = read_npz(io);
    return r;
  }();
  return s;
}

#define REQUIRE_SHARED()                            \
  Shared& S = shared();                             \
  if (!S.skip.empty()) GTEST_SKIP() << S.skip;

// The first `n_frames` frames of a (1, 8, 3, H, W) fixture input.
std::vector<float> frames(const Array& a, int n_frames) {
  std::vector<float> v = a.to_f32();
  v.resize(v.size() / a.dim(1) * n_frames);
  return v;
}

double max_abs(const std::vector<double>& v) {
  double m = 0;
  for (double x : v) m = std::max(m, std::abs(x));
  return m;
}

// Compares `got` against the fixture's `key` with the README tolerance; prints both numbers.
void compare(const ArrayMap& io, const std::string& key, const std::vector<float>& got) {
  const bool f64 = io.count(key + "__f64") != 0;
  const Array& ref = require(io, f64 ? key + "__f64" : key, "tiny_io.npz");
  const std::vector<double> want = ref.to_f64();
  ASSERT_EQ(got.size(), want.size()) << key << ": shape " << ref.shape_str();
  const double noise = io.count("noise__" + key) ? io.at("noise__" + key).to_f64()[0] : 0.0;
  const double tol = std::max(50 * noise, 1e-5 * max_abs(want));
  double err = 0;
  for (size_t i = 0; i < got.size(); ++i) {
    const double d = std::abs(double(got[i]) - want[i]);
    err = std::isnan(d) ? INFINITY : std::max(err, d);
  }
  std::printf("  %-32s max err %.3e  tol %.3e  (%s, noise %.2e)\n", key.c_str(), err, tol,
              f64 ? "f64" : "f32", noise);
  EXPECT_LE(err, tol) << key;
}

void compare_dbg(const ArrayMap& io, const std::string& key, const std::vector<float>& got) {
  const Array& ref = require(io, key, "tiny_io.npz");
  const std::vector<float> want = ref.to_f32();
  ASSERT_EQ(got.size(), want.size()) << key << ": shape " << ref.shape_str();
  const double tol = 1e-4 * test::max_abs(want);
  const double err = test::max_abs_diff(got, want);
  std::printf("  %-32s max err %.3e  tol %.3e\n", key.c_str(), err, tol);
  EXPECT_LE(err, tol) << key;
}

// vertices or joints + full_cam_t, per frame.
std::vector<float> plus_full_cam(const std::vector<float>& pts, const std::vector<float>& t, int N) {
  std::vector<float> out = pts;
  const size_t per = pts.size() / size_t(N);
  for (int n = 0; n < N; ++n)
    for (size_t i = 0; i < per; ++i) out[size_t(n) * per + i] += t[size_t(n) * 3 + i % 3];
  return out;
}

void compare_outputs(const ArrayMap& io, const std::string& prefix, const NetOutputs& o,
                     bool features) {
  if (!o.pred_vertices.empty()) {
    compare(io, prefix + "pred_vertices", o.pred_vertices);
    compare(io, prefix + "pred_keypoints_3d", o.pred_keypoints_3d);
    compare(io, prefix + "pred_keypoints_2d", o.pred_keypoints_2d);
    compare(io, prefix + "pred_vertices_full_cam", plus_full_cam(o.pred_vertices, o.full_cam_t, o.N));
    compare(io, prefix + "pred_keypoints_3d_full_cam",
            plus_full_cam(o.pred_keypoints_3d, o.full_cam_t, o.N));
  }
  if (features) {
    compare(io, prefix + "feat_crop", o.feat_crop);
    compare(io, prefix + "feat_full", o.feat_full);
  }
  compare(io, prefix + "token_out", o.token_out);
  compare(io, prefix + "pred_hand_pose_6d", o.pred_hand_pose_6d);
  compare(io, prefix + "global_orient", o.global_orient);
  compare(io, prefix + "hand_pose", o.hand_pose);
  compare(io, prefix + "betas", o.betas);
  compare(io, prefix + "pred_cam", o.pred_cam);
  compare(io, prefix + "pred_depth", o.pred_depth);
  compare(io, prefix + "pred_cam_t", o.pred_cam_t);
  compare(io, prefix + "full_cam_t", o.full_cam_t);
}

// One network per backend per process, with the checkpoint's hand model. They are released by
// a global test environment's TearDown, before main returns: a function-local static would be
// destroyed during exit, after the Vulkan driver's own static teardown (SwiftShader then
// crashes in vkDestroyDevice).
std::map<Backend, std::unique_ptr<Network>> g_nets;

class ReleaseNetworks : public testing::Environment {
 public:
  void TearDown() override { g_nets.clear(); }
};
[[maybe_unused]] testing::Environment* const g_release_networks =
    testing::AddGlobalTestEnvironment(new ReleaseNetworks);

class NetworkFixture : public testing::TestWithParam<Backend> {
 protected:
  Network& net() {
    auto& n = g_nets[GetParam()];
    if (!n) {
      NetworkOptions o;
      o.backend = GetParam();
      Shared& S = shared();
      n = make_network(*S.weights, o, S.mano ? &*S.mano : nullptr);
    }
    return *n;
  }
};

TEST_P(NetworkFixture, VideoWindow) {
  REQUIRE_SHARED();
  WindowInput in;
  in.B = 1;
  in.T = 8;
  in.img = S.io.at("img").to_f32();
  in.orig_img = S.io.at("orig_img").to_f32();
  compare_outputs(S.io, "", net().run(in, true), true);
}

TEST_P(NetworkFixture, ImageMode) {
  REQUIRE_SHARED();
  WindowInput in;
  in.B = 1;
  in.T = 1;
  in.img = frames(S.io.at("img"), 1);
  in.orig_img = frames(S.io.at("orig_img"), 1);
  compare_outputs(S.io, "img1_", net().run(in, true), true);
}

TEST_P(NetworkFixture, TwoClipsOfFour) {
  REQUIRE_SHARED();
  WindowInput in;
  in.B = 2;
  in.T = 4;
  in.img = S.io.at("img").to_f32();
  in.orig_img = S.io.at("orig_img").to_f32();
  const NetOutputs o = net().run(in, true);
  compare_outputs(S.io, "b2t4_", o, false);
  // The ViT does not see the clip structure: the features equal the video window's.
  compare(S.io, "feat_crop", o.feat_crop);
  compare(S.io, "feat_full", o.feat_full);
}

INSTANTIATE_TEST_SUITE_P(Backends, NetworkFixture, testing::Values(Backend::Cpu, Backend::Vulkan),
                         [](const auto& i) { return std::string(backend_name(i.param)); });

TEST(NetworkRefFixture, Intermediates) {
  REQUIRE_SHARED();
  for (const std::string prefix : {"", "img1_"}) {
    WindowInput in;
    in.B = 1;
    in.T = prefix.empty() ? 8 : 1;
    in.img = frames(S.io.at("img"), in.T);
    in.orig_img = frames(S.io.at("orig_img"), in.T);
    std::map<std::string, std::vector<float>> seen;
    ref::Tap tap = [&](const std::string& name, const float* d, size_t n) {
      seen[name].assign(d, d + n);
    };
    S.net->run(in, false, &tap);
    int checked = 0;
    for (const auto& [name, values] : seen) {
      const std::string key = prefix + "dbg_" + name;
      const std::string alt = prefix + "dbg_vit_" + name;  // block0_crop is stored as vit_block0
      if (S.io.count(key)) {
        compare_dbg(S.io, key, values);
        ++checked;
      } else if (S.io.count(alt)) {
        compare_dbg(S.io, alt, values);
        ++checked;
      }
    }
    // Every dbg_* array in the fixture must have met its tap.
    int present = 0;
    for (const auto& [k, a] : S.io)
      if (k.rfind(prefix + "dbg_", 0) == 0) ++present;
    EXPECT_EQ(checked, present) << "prefix '" << prefix << "'";
  }
}

}  // namespace
}  // namespace haptic
