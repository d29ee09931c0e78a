// MANO on Vulkan against the official layer's outputs (fixtures/mano_io.npz on the synthetic
// model mano_synth.npz) and against the CPU path at random poses and betas, batch 1, 7 and 64.
//
// Tolerance: against the fixtures, the README's max(50 × noise__<key>, 1e-5 × max|ref|) on the
// float64 references. Against the CPU path (double accumulation), the float32 kernel's error
// is that of 135-term corrective sums and 16-term skinning sums of O(0.1 m) values: we allow
// 1e-5 of the largest coordinate (≈ 2·√135·u relative with margin), far below any wrong index.
#include "model/io/npz.h"
#include "model/mano/synthetic_hand.h"
#include "model/mano_vk.h"
#include "model/ref/mano_ref.h"
#include "tests/testutil.h"

#include <Eigen/Geometry>

#include <cstdio>
#include <random>
#include <set>
#include <string>
#include <tuple>

namespace haptic::test {
namespace {

// The lp kernel only where its texels fit the device.
constexpr const char* kLpNotSupported =
    "not supported: mano_skin_lp (its texel buffers exceed this device's maxTexelBufferElements or "
    "alignment; the generic kernel has its own test); ran ";

struct Gpu {
  ops::Device dev{vk()};
  hvk::Arena weights{vk()}, acts{vk()};
};

// `ran`: the shaders the recorder dispatched (the lp kernel asked for may not fit the device).
ref::ManoOutput run_vk(const ManoModel& m, const std::vector<float>& R, const std::vector<float>& betas,
                       int N, std::set<std::string>* ran = nullptr) {
  Gpu g;
  ManoVk mano(m, g.dev, g.weights);
  hvk::Slice r = g.dev.upload(R), b = g.dev.upload(betas);
  g.dev.rec().begin();
  auto o = mano.record(g.dev.gpu(), g.acts, r, 0, b, 0, uint32_t(m.nb), N);
  g.dev.rec().submit();
  if (ran) *ran = g.dev.rec().shaders_run();
  ref::ManoOutput out;
  out.N = N;
  out.vertices = g.dev.download(o.vertices, size_t(N) * m.V * 3);
  out.joints = g.dev.download(o.joints, size_t(N) * m.num_out_joints() * 3);
  out.joints16 = g.dev.download(o.joints16, size_t(N) * m.J * 3);
  return out;
}

// Both skinning kernels on every device, one test each: mano_skin.comp (generic) and
// mano_skin_lp.comp (lp; "not supported" where its texels do not fit the device).
class ManoVk : public testing::TestWithParam<const char*> {};

TEST_P(ManoVk, MatchesFixture) {
  const char* kernel = GetParam();
  HAPTIC_REQUIRE_FIXTURE(model_path, "mano_synth.npz");
  HAPTIC_REQUIRE_FIXTURE(io_path, "mano_io.npz");
  const ManoModel m = load_mano(model_path);
  const ArrayMap io = read_npz(io_path);
  const Array& pose = require(io, "full_pose", "mano_io.npz");
  const int N = int(pose.dim(0));
  std::set<std::string> ran;
  {
    EnvGuard env("HAPTIC_MANO_KERNEL", kernel);
    const auto got = run_vk(m, pose.to_f32(), require(io, "betas", "mano_io.npz").to_f32(), N, &ran);
    if (std::string(kernel) == "lp" && !ran.count("mano_skin_lp")) GTEST_SKIP() << kLpNotSupported << joined(ran);
    for (auto [key, values] : {std::pair{"vertices", &got.vertices}, {"joints", &got.joints},
                               {"joints16", &got.joints16}}) {
      const auto want = require(io, std::string(key) + "__f64", "mano_io.npz").to_f64();
      const double noise = io.at(std::string("noise__") + key).to_f64()[0];
      double mx = 0, err = 0;
      ASSERT_EQ(values->size(), want.size()) << key;
      for (size_t i = 0; i < want.size(); ++i) {
        mx = std::max(mx, std::abs(want[i]));
        err = std::max(err, std::abs(double((*values)[i]) - want[i]));
      }
      const double tol = std::max(50 * noise, 1e-5 * mx);
      std::printf("  %-7s %-10s max err %.3e  tol %.3e  (noise %.2e)\n", kernel, key, err, tol, noise);
      EXPECT_LE(err, tol) << key;
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Kernels, ManoVk, testing::Values("generic", "lp"),
                         [](const auto& i) { return std::string(i.param); });

class ManoVkBatch : public testing::TestWithParam<std::tuple<int, std::string>> {};

TEST_P(ManoVkBatch, MatchesCpuPath) {
  // A string, not a const char*: gtest prints a tuple's pointers with their address, and ctest's
  // test names carry that print.
  const int N = std::get<0>(GetParam());
  const char* const kernel = std::get<1>(GetParam()).c_str();
  const uint64_t seed = 900 + N;
  SCOPED_TRACE("seed " + std::to_string(seed));
  const ManoModel m = mano_from_arrays(make_synthetic_hand(7), "mano.", "synthetic hand");
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> nd(0, 1);
  std::vector<float> R(size_t(N) * m.J * 9), betas(size_t(N) * m.nb);
  for (int i = 0; i < N * m.J; ++i) {
    Eigen::Vector3d axis(nd(rng), nd(rng), nd(rng));
    const Eigen::Matrix3d r = Eigen::AngleAxisd(0.6 * axis.norm(), axis.normalized()).toRotationMatrix();
    for (int e = 0; e < 9; ++e) R[size_t(i) * 9 + e] = float(r(e / 3, e % 3));
  }
  for (auto& b : betas) b = float(nd(rng));
  const auto want = ref::ManoRef(m).forward(R.data(), betas.data(), N);
  // Both skinning kernels on every device (mano_skin.comp, and mano_skin_lp.comp of CPU
  // devices with its blocks of 16 items and 8 vertices: 7, 13 and 20 leave a short last item
  // block, and the synthetic hand's 778 vertices a short last vertex block).
  std::set<std::string> ran;
  {
    EnvGuard env("HAPTIC_MANO_KERNEL", kernel);
    const auto got = run_vk(m, R, betas, N, &ran);
    if (std::string(kernel) == "lp" && !ran.count("mano_skin_lp")) GTEST_SKIP() << kLpNotSupported << joined(ran);
    const double tol = 1e-5 * max_abs(want.vertices);
    const double ev = max_abs_diff(got.vertices, want.vertices);
    const double ej = max_abs_diff(got.joints, want.joints);
    std::printf("  %s N=%d vertices max err %.3e, joints %.3e, tol %.3e\n", kernel, N, ev, ej, tol);
    EXPECT_LE(ev, tol);
    EXPECT_LE(ej, tol);
  }
}

INSTANTIATE_TEST_SUITE_P(Batches, ManoVkBatch,
                         testing::Combine(testing::Values(1, 7, 13, 20, 64),
                                          testing::Values(std::string("generic"), std::string("lp"))),
                         [](const auto& i) {
                           return "N" + std::to_string(std::get<0>(i.param)) + "_" + std::get<1>(i.param);
                         });

}  // namespace
}  // namespace haptic::test
