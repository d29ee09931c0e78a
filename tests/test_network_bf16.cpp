// The CPU path in bf16 (`--precision bf16`, model/ref/gemm_bf16.h) on the tiny fixture model
// against the official float32 implementation's outputs (tests/fixtures/tiny_io.npz) and against
// our own float32 path, for the three fixture windows (1x8, image mode 1x1, 2 clips of 4).
// ctest runs it once per way of computing the bf16 products (HAPTIC_BF16_GEMM=onednn|emulated,
// tests/CMakeLists.txt), so both are held to the same bars; the onednn row skips as "not
// supported" where oneDNN has no bf16 matmul (below AVX-512: the AVX2 EPYCs).
//
// Bars (issue 25), as a fraction of the official output's range (max - min over the window):
//   pred_cam_t, full_cam_t within 2 %, token_out within 5 %. Measured on the AVX512-BF16
//   EPYC: 0.13-0.28 % (oneDNN and emulated alike), so the bars leave a 7-18x margin. bf16 keeps 8
//   significant bits (unit roundoff u = 2^-9 = 0.2 %); every product's operands are rounded
//   afresh, so the error stays near u rather than growing with depth: a 2 % error would mean
//   ~10 u, an accumulation or a layer gone wrong.
// "Really bf16": the bf16 outputs must differ from our float32 path's by more than 1e-4 of the
//   range on token_out. The float32 path is within 1e-5 x max|ref| of the official outputs
//   (test_network_fixture), i.e. a run that silently computed float32 differs by < 1e-5; real
//   bf16 moves token_out by ~u (measured 2.7e-3 of the range).
#include "model/io/npz.h"
#include "model/io/random_weights.h"
#include "model/mano/synthetic_hand.h"
#include "model/io/weights.h"
#include "model/network.h"
#include "model/ref/gemm_bf16.h"
#include "model/ref/network_ref.h"
#include "tests/testutil.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <string>
#include <tuple>
#include <unistd.h>

namespace haptic {
namespace {

namespace fs = std::filesystem;

struct Shared {
  std::unique_ptr<Weights> weights;
  std::optional<ManoModel> mano;
  std::unique_ptr<Network> f32, bf16;
  ArrayMap io;
  std::string skip;
};

// tiny.ckpt converted once per process (as test_network_fixture does) and both networks built.
Shared& shared() {
  static Shared s = [] {
    Shared r;
    const std::string ckpt = test::fixture("tiny.ckpt"), io = test::fixture("tiny_io.npz");
    if (ckpt.empty() || io.empty())
      throw std::runtime_error("fixtures tiny.ckpt / tiny_io.npz missing from HAPTIC_FIXTURES");
    const char* way = std::getenv("HAPTIC_BF16_GEMM");
    if (way && std::string(way) == "onednn" && !ref::onednn_bf16_supported()) {
      r.skip = "HAPTIC_BF16_GEMM=onednn not supported: this oneDNN has no bf16 matmul on this CPU";
      return r;
    }
    const char* src = std::getenv("HAPTIC_SOURCE");
    const fs::path root = src && *src ? fs::path(src) : fs::path(__FILE__).parent_path().parent_path();
    if (std::system("/usr/bin/python3 -c 'import torch, numpy' >/dev/null 2>&1") != 0) {
      r.skip = "/usr/bin/python3 has no torch (Debian python3-torch) to read tiny.ckpt";
      return r;
    }
    const fs::path out = fs::temp_directory_path() /
                         ("haptic_tiny_bf16_" + std::to_string(::getpid()) + ".safetensors");
    const std::string cmd = "/usr/bin/python3 '" + (root / "tests/py/ckpt_to_safetensors.py").string() +
                            "' '" + ckpt + "' '" + out.string() + "'";
    if (std::system(cmd.c_str()) != 0) throw std::runtime_error("failed: " + cmd);
    r.weights = std::make_unique<Weights>(load_weights(out.string()));
    fs::remove(out);
    r.mano = mano_from_weights(*r.weights);
    NetworkOptions o;
    o.backend = Backend::Cpu;
    r.f32 = make_network(*r.weights, o, r.mano ? &*r.mano : nullptr);
    o.precision = Precision::Bf16;
    r.bf16 = make_network(*r.weights, o, r.mano ? &*r.mano : nullptr);
    r.io = read_npz(io);
    return r;
  }();
  return s;
}

#define REQUIRE_SHARED()                            \
  Shared& S = shared();                             \
  if (!S.skip.empty()) GTEST_SKIP() << S.skip;

std::vector<float> frames(const Array& a, int n_frames) {
  std::vector<float> v = a.to_f32();
  v.resize(v.size() / a.dim(1) * n_frames);
  return v;
}

struct Errors {
  double range, to_ref, to_f32;  // to_*: max |difference| / range
};

Errors errors(const ArrayMap& io, const std::string& key, const std::vector<float>& bf16,
              const std::vector<float>& f32) {
  const std::vector<double> ref =
      require(io, io.count(key + "__f64") ? key + "__f64" : key, "tiny_io.npz").to_f64();
  EXPECT_EQ(ref.size(), bf16.size()) << key;
  const auto [lo, hi] = std::minmax_element(ref.begin(), ref.end());
  Errors e{*hi - *lo, 0, 0};
  for (size_t i = 0; i < std::min(ref.size(), bf16.size()); ++i) {
    const double d = std::abs(double(bf16[i]) - ref[i]), g = std::abs(double(bf16[i]) - f32[i]);
    e.to_ref = std::isnan(d) ? INFINITY : std::max(e.to_ref, d);
    e.to_f32 = std::isnan(g) ? INFINITY : std::max(e.to_f32, g);
  }
  e.to_ref /= e.range;
  e.to_f32 /= e.range;
  std::printf("  %-28s range %.3e  bf16-official %.2e  bf16-f32 %.2e of the range\n", key.c_str(), e.range,
              e.to_ref, e.to_f32);
  return e;
}

void check_window(const std::string& prefix, const WindowInput& in) {
  Shared& S = shared();
  std::printf("  bf16 products on %s\n", ref::bf16_gemm_name(ref::bf16_gemm()));
  const NetOutputs b = S.bf16->run(in, false), f = S.f32->run(in, false);
  EXPECT_LE(errors(S.io, prefix + "pred_cam_t", b.pred_cam_t, f.pred_cam_t).to_ref, 0.02);
  EXPECT_LE(errors(S.io, prefix + "full_cam_t", b.full_cam_t, f.full_cam_t).to_ref, 0.02);
  const Errors tok = errors(S.io, prefix + "token_out", b.token_out, f.token_out);
  EXPECT_LE(tok.to_ref, 0.05);
  EXPECT_GT(tok.to_f32, 1e-4) << "bf16 outputs within float32 noise of the float32 path's: not bf16";
  // The rest, outside the bar, as regression guards: the heads' outputs at the cam_t
  // bar (measured <= 0.34 % of the range, 6x margin); MANO's joints and vertices at 3 % (measured
  // <= 0.98 %: MANO turns 16 rotations into 778 points, so the pose's error adds up along the
  // kinematic chain, ~3x the pose's own).
  for (const auto& [key, got, f32, bar] :
       {std::tuple{"pred_hand_pose_6d", &b.pred_hand_pose_6d, &f.pred_hand_pose_6d, 0.02},
        std::tuple{"betas", &b.betas, &f.betas, 0.02}, std::tuple{"pred_cam", &b.pred_cam, &f.pred_cam, 0.02},
        std::tuple{"pred_keypoints_3d", &b.pred_keypoints_3d, &f.pred_keypoints_3d, 0.03},
        std::tuple{"pred_vertices", &b.pred_vertices, &f.pred_vertices, 0.03}}) {
    if (got->empty()) continue;
    EXPECT_LE(errors(S.io, prefix + key, *got, *f32).to_ref, bar) << key;
  }
  double mm = 0;
  for (size_t i = 0; i < b.pred_keypoints_3d.size(); ++i)
    mm = std::max(mm, 1000.0 * std::abs(double(b.pred_keypoints_3d[i]) - f.pred_keypoints_3d[i]));
  std::printf("  joints (MANO, camera-free): bf16 - f32 max %.3f mm\n", mm);
}

TEST(CpuBf16, VideoWindow) {
  REQUIRE_SHARED();
  WindowInput in;
  in.B = 1;
  in.T = 8;
  in.img = S.io.at("img").to_f32();
  in.orig_img = S.io.at("orig_img").to_f32();
  check_window("", in);
}

TEST(CpuBf16, ImageMode) {
  REQUIRE_SHARED();
  WindowInput in;
  in.B = 1;
  in.T = 1;
  in.img = frames(S.io.at("img"), 1);
  in.orig_img = frames(S.io.at("orig_img"), 1);
  check_window("img1_", in);
}

TEST(CpuBf16, TwoClipsOfFour) {
  REQUIRE_SHARED();
  WindowInput in;
  in.B = 2;
  in.T = 4;
  in.img = S.io.at("img").to_f32();
  in.orig_img = S.io.at("orig_img").to_f32();
  check_window("b2t4_", in);
}

TEST(CpuBf16, NamesItsPrecision) {
  REQUIRE_SHARED();
  EXPECT_NE(S.bf16->device_name().find("bf16"), std::string::npos) << S.bf16->device_name();
  EXPECT_EQ(S.f32->device_name().find("bf16"), std::string::npos) << S.f32->device_name();
}

TEST(CpuBf16, UnimplementedPrecisionsAreRefused) {
  REQUIRE_SHARED();
  NetworkOptions o;
  o.backend = Backend::Cpu;
  o.precision = Precision::F16;
  EXPECT_NE(test::error_of([&] { make_network(*S.weights, o); }).find("--precision f16 (--f16) with --backend cpu"),
            std::string::npos);
  o.precision = Precision::F32;
  o.f16_weights = true;  // the older spelling is the same request
  EXPECT_NE(test::error_of([&] { make_network(*S.weights, o); }).find("the CPU path has no fp16"),
            std::string::npos);
  // Vulkan is never opened for this: the check comes first.
  EXPECT_NE(test::error_of([] { check_precision(Backend::Vulkan, Precision::Bf16); })
                .find("--precision bf16 with --backend vulkan"),
            std::string::npos);
  EXPECT_EQ(test::error_of([] { check_precision(Backend::Vulkan, Precision::F16); }), "<no InputError>");
  EXPECT_EQ(parse_precision("bf16"), Precision::Bf16);
  EXPECT_NE(test::error_of([] { parse_precision("fp8"); }).find("expected f32, f16 or bf16"), std::string::npos);
}

// The released-size model (ViT-H + decoder) on random weights: f32 against bf16, one video
// window, cold (first window: GEMM table, oneDNN kernels) and steady; the outputs' differences
// and the joints' in mm. Minutes on 2 cores and ~7 GB: run by hand for the note,
//   test_network_bf16 --gtest_also_run_disabled_tests --gtest_filter='*Released*'
TEST(CpuBf16, DISABLED_ReleasedSizeSpeedAndError) {
  const ModelConfig c = ModelConfig{};
  const Weights w = random_weights(c, 7);
  // The synthetic MANO-structured hand (SPEC §6) for joints and vertices in metres.
  const std::optional<ManoModel> mano = mano_from_arrays(make_synthetic_hand(3), "mano.", "synthetic hand");
  WindowInput in;
  in.B = 1;
  in.T = 8;
  in.img = test::random_floats(size_t(in.T) * 3 * c.image_size * c.image_size, 11);
  in.orig_img = test::random_floats(in.img.size(), 12);
  using sec = std::chrono::duration<double>;
  auto timed = [&](Network& n, NetOutputs& o) {
    const auto t0 = std::chrono::steady_clock::now();
    o = n.run(in, false);
    return sec(std::chrono::steady_clock::now() - t0).count();
  };
  NetworkOptions o;
  o.backend = Backend::Cpu;
  NetOutputs f, b;
  auto t0 = std::chrono::steady_clock::now();
  auto f32 = make_network(w, o, mano ? &*mano : nullptr);
  const double load_f32 = sec(std::chrono::steady_clock::now() - t0).count();
  const double f32_cold = timed(*f32, f), f32_steady = timed(*f32, f);
  f32.reset();
  o.precision = Precision::Bf16;
  t0 = std::chrono::steady_clock::now();
  auto bf16 = make_network(w, o, mano ? &*mano : nullptr);
  const double load_bf16 = sec(std::chrono::steady_clock::now() - t0).count();
  const double bf16_cold = timed(*bf16, b), bf16_steady = timed(*bf16, b);
  std::printf("  released size, 1x8 window, %s: load f32 %.1f s, bf16 %.1f s; window f32 %.1f s cold, %.1f s "
              "steady; bf16 %.1f s cold, %.1f s steady (%.2fx, %.2fx)\n",
              bf16->device_name().c_str(), load_f32, load_bf16, f32_cold, f32_steady, bf16_cold, bf16_steady,
              f32_cold / bf16_cold, f32_steady / bf16_steady);
  auto rel = [](const std::vector<float>& x, const std::vector<float>& y) {
    const auto [lo, hi] = std::minmax_element(x.begin(), x.end());
    return test::max_abs_diff(x, y) / (*hi - *lo);
  };
  std::printf("  bf16 - f32 of the f32 range: token_out %.2e, pred_cam_t %.2e, full_cam_t %.2e\n",
              rel(f.token_out, b.token_out), rel(f.pred_cam_t, b.pred_cam_t), rel(f.full_cam_t, b.full_cam_t));
  if (!f.pred_keypoints_3d.empty())
    std::printf("  joints bf16 - f32: max %.3f mm; vertices %.3f mm\n",
                1000 * test::max_abs_diff(f.pred_keypoints_3d, b.pred_keypoints_3d),
                1000 * test::max_abs_diff(f.pred_vertices, b.pred_vertices));
}

}  // namespace
}  // namespace haptic
