// The Vulkan network against the CPU reference path on random weights at sizes unlike the
// released model: odd widths and head counts, several clips, T ≠ 8, image mode, fp16 weights.
//
// Tolerance: both sides are float32 with different summation orders; through a few layers
// their difference stays at the float32 noise floor (~1e-6 of the largest value, as the
// fixtures' f32-vs-f64 floors show). We allow 2e-5 of each output's largest magnitude: 20× that
// floor, and still below the ≥ 170× floor that each plausible mistake of the fixtures README
// moves the outputs by. fp16 weights are compared to the CPU path on the same fp16-rounded
// weights, so only the summation order differs there too.
#include "model/network.h"
#include "model/ref/network_ref.h"
#include "model/io/random_weights.h"
#include "tests/testutil.h"

#include <cstdio>

namespace haptic::test {
using haptic::random_weights;
namespace {

ModelConfig odd_config() {
  ModelConfig c;
  c.vit.embed_dim = 36;
  c.vit.depth = 2;
  c.vit.num_heads = 3;
  c.vit.mlp_dim = 50;
  c.dec.dim = 48;
  c.dec.depth = 2;
  c.dec.heads = 3;
  c.dec.dim_head = 10;
  c.dec.mlp_dim = 40;
  c.dec.context_dim = 36;
  c.dec.num_frames = 5;
  c.validate();
  return c;
}

void expect_close(const char* what, const std::vector<float>& got, const std::vector<float>& want) {
  ASSERT_EQ(got.size(), want.size()) << what;
  const double tol = 2e-5 * std::max(max_abs(want), 1e-30);
  const double err = max_abs_diff(got, want);
  std::printf("  %-20s max err %.3e  tol %.3e  (max |ref| %.3g)\n", what, err, tol, max_abs(want));
  EXPECT_LE(err, tol) << what;
}

void compare(const NetOutputs& g, const NetOutputs& r, bool features) {
  if (features) {
    expect_close("feat_crop", g.feat_crop, r.feat_crop);
    expect_close("feat_full", g.feat_full, r.feat_full);
  }
  expect_close("token_out", g.token_out, r.token_out);
  expect_close("pred_hand_pose_6d", g.pred_hand_pose_6d, r.pred_hand_pose_6d);
  expect_close("global_orient", g.global_orient, r.global_orient);
  expect_close("hand_pose", g.hand_pose, r.hand_pose);
  expect_close("betas", g.betas, r.betas);
  expect_close("pred_cam", g.pred_cam, r.pred_cam);
  expect_close("pred_depth", g.pred_depth, r.pred_depth);
  expect_close("pred_cam_t", g.pred_cam_t, r.pred_cam_t);
  expect_close("full_cam_t", g.full_cam_t, r.full_cam_t);
}

WindowInput random_window(const ModelConfig& c, int B, int T, uint64_t seed) {
  WindowInput in;
  in.B = B;
  in.T = T;
  const size_t n = size_t(B) * T * 3 * c.image_size * c.image_size;
  in.img = random_floats(n, seed, -2.f, 2.f);
  in.orig_img = random_floats(n, seed + 1, -2.f, 2.f);
  return in;
}

Weights rounded_to_f16(Weights w) {
  for (auto& [k, a] : w.tensors)
    if (a.shape.size() >= 2) a = a.cast(DType::F16).cast(DType::F32);
  return w;
}

struct Case {
  int B, T;
  bool f16;
};

class NetworkVk : public testing::TestWithParam<Case> {};

TEST_P(NetworkVk, MatchesCpuReference) {
  const Case k = GetParam();
  const uint64_t seed = 4242 + k.B * 10 + k.T;
  SCOPED_TRACE("seed " + std::to_string(seed));
  const ModelConfig c = odd_config();
  Weights w = random_weights(c, seed);
  if (k.f16) w = rounded_to_f16(w);
  NetworkOptions o;
  o.backend = Backend::Vulkan;
  o.f16_weights = k.f16;
  auto vk_net = make_network(w, o);
  ref::RefNetwork cpu(w);
  const WindowInput in = random_window(c, k.B, k.T, seed + 7);
  compare(vk_net->run(in, true), cpu.run(in, true), true);
}

INSTANTIATE_TEST_SUITE_P(Windows, NetworkVk,
                         testing::Values(Case{2, 5, false}, Case{1, 1, false}, Case{3, 2, false},
                                         Case{1, 4, true}),
                         [](const auto& i) {
                           return "B" + std::to_string(i.param.B) + "T" + std::to_string(i.param.T) +
                                  (i.param.f16 ? "_f16" : "");
                         });

}  // namespace
}  // namespace haptic::test

namespace haptic::test {
namespace {

// fp16 weight storage against the float32 model: every matmul weight rounded to half (relative
// error up to 2^-11 ≈ 4.9e-4 each) perturbs the outputs by a few 1e-4 of their scale through
// these few layers; we allow 1e-2 of each output's largest magnitude (measured below ~2e-3).
// The fp32 comparison above stays at 2e-5, so a broken half decode still fails one of the two.
TEST(NetworkVkF16, CloseToFloat32Model) {
  const uint64_t seed = 777;
  SCOPED_TRACE("seed " + std::to_string(seed));
  const ModelConfig c = odd_config();
  const Weights w = random_weights(c, seed);
  NetworkOptions o;
  o.backend = Backend::Vulkan;
  o.f16_weights = true;
  auto half = make_network(w, o);
  ref::RefNetwork full(w);
  const WindowInput in = random_window(c, 2, 3, seed + 1);
  const NetOutputs g = half->run(in, false), r = full.run(in, false);
  for (auto [name, a, b] : {std::tuple{"token_out", &g.token_out, &r.token_out},
                            {"pred_hand_pose_6d", &g.pred_hand_pose_6d, &r.pred_hand_pose_6d},
                            {"betas", &g.betas, &r.betas},
                            {"pred_cam", &g.pred_cam, &r.pred_cam},
                            {"pred_depth", &g.pred_depth, &r.pred_depth}}) {
    const double tol = 1e-2 * max_abs(*b), err = max_abs_diff(*a, *b);
    std::printf("  fp16 %-18s max err %.3e (%.2e of max)  tol %.3e\n", name, err, err / max_abs(*b), tol);
    EXPECT_LE(err, tol) << name;
  }
}

// What the bench reports as device memory: the bytes in use, not whole arena blocks. fp16
// storage halves the matrices (norms and biases stay float32), and a window's activations
// come on top of the weights, inside what the arenas hold.
TEST(NetworkVkMemory, ReportsBytesInUse) {
  const ModelConfig c = odd_config();
  const Weights w = random_weights(c, 5);
  double file_bytes = 0;
  for (const auto& [k, a] : w.tensors) file_bytes += double(a.numel()) * 4;
  NetworkOptions o;
  o.backend = Backend::Vulkan;
  auto full = make_network(w, o);
  o.f16_weights = true;
  auto half = make_network(w, o);
  const WindowInput in = random_window(c, 1, 2, 9);
  full->run(in, false);
  const Network::DeviceMemory f = full->device_memory(), h = half->device_memory();
  std::printf("  f32: weights %llu, activations %llu, held %llu bytes (file %.0f); f16 weights %llu\n",
              (unsigned long long)f.weights, (unsigned long long)f.activations,
              (unsigned long long)f.reserved, file_bytes, (unsigned long long)h.weights);
  EXPECT_GT(double(f.weights), 0.5 * file_bytes);
  EXPECT_LT(double(f.weights), 2.0 * file_bytes);
  EXPECT_GT(f.activations, 0u);
  EXPECT_GE(f.reserved, f.weights + f.activations);
  EXPECT_LT(double(h.weights), 0.75 * double(f.weights));
  EXPECT_GT(double(h.weights), 0.4 * double(f.weights));
}

}  // namespace
}  // namespace haptic::test
