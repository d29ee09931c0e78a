// CPU MANO (SPEC §2) against the official implementation's outputs (fixtures/mano_io.npz on
// fixtures/mano_synth.npz), plus properties that need no fixture, and the hand-model loaders.
#include "model/io/npz.h"
#include "model/io/safetensors.h"
#include "model/mano/mano_model.h"
#include "model/mano/synthetic_hand.h"
#include "model/ref/mano_ref.h"
#include "tests/testutil.h"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <unistd.h>

namespace {

using haptic::ManoModel;
using haptic::ref::ManoOutput;
using haptic::ref::ManoRef;

double max_diff(const std::vector<float>& a, const std::vector<double>& b) {
  if (a.size() != b.size()) return INFINITY;
  double m = 0;
  for (size_t i = 0; i < a.size(); ++i) m = std::max(m, std::abs(double(a[i]) - b[i]));
  return m;
}

void expect_close(const haptic::ArrayMap& io, const std::string& key, const std::vector<float>& got) {
  const bool has64 = io.count(key + "__f64") != 0;
  const std::vector<double> ref = io.at(has64 ? key + "__f64" : key).to_f64();
  double amax = 0;
  for (double x : ref) amax = std::max(amax, std::abs(x));
  const double noise = io.count("noise__" + key) ? io.at("noise__" + key).to_f64()[0] : 0.0;
  const double tol = std::max(50 * noise, 1e-5 * amax), err = max_diff(got, ref);
  std::printf("%-18s max err %.3e  tol %.3e  (vs %s)\n", key.c_str(), err, tol, has64 ? "f64" : "f32");
  EXPECT_LE(err, tol) << key;
}

TEST(ManoRef, MatchesOfficialFixture) {
  HAPTIC_REQUIRE_FIXTURE(model_path, "mano_synth.npz");
  HAPTIC_REQUIRE_FIXTURE(io_path, "mano_io.npz");
  ManoModel m = haptic::load_mano(model_path);
  haptic::ArrayMap io = haptic::read_npz(io_path);
  const auto& pose = haptic::require(io, "full_pose", {-1, 16, 3, 3}, io_path);
  const int N = int(pose.dim(0));
  ManoOutput o = ManoRef(m).forward(pose.to_f32().data(), io.at("betas").to_f32().data(), N, true);
  expect_close(io, "vertices", o.vertices);
  expect_close(io, "joints", o.joints);
  expect_close(io, "joints16", o.joints16);
  expect_close(io, "dbg_v_shaped", o.v_shaped);
  expect_close(io, "dbg_j_rest", o.j_rest);
  expect_close(io, "dbg_pose_feature", o.pose_feature);
  expect_close(io, "dbg_v_posed", o.v_posed);
  expect_close(io, "dbg_A", o.A);
}

ManoModel synth() { return haptic::mano_from_arrays(haptic::make_synthetic_hand(0), "mano.", "synthetic"); }

std::vector<float> rotation(double ax, double ay, double az, double angle) {
  double n = std::sqrt(ax * ax + ay * ay + az * az);
  ax /= n, ay /= n, az /= n;
  double c = std::cos(angle), s = std::sin(angle), t = 1 - c;
  return {float(t * ax * ax + c), float(t * ax * ay - s * az), float(t * ax * az + s * ay),
          float(t * ax * ay + s * az), float(t * ay * ay + c), float(t * ay * az - s * ax),
          float(t * ax * az - s * ay), float(t * ay * az + s * ax), float(t * az * az + c)};
}

TEST(ManoRef, RestPoseGivesTheTemplate) {
  ManoModel m = synth();
  std::vector<float> R(16 * 9, 0.f), b(10, 0.f);
  for (int j = 0; j < 16; ++j) R[j * 9] = R[j * 9 + 4] = R[j * 9 + 8] = 1.f;
  ManoOutput o = ManoRef(m).forward(R.data(), b.data(), 1, true);
  EXPECT_LE(haptic::test::max_abs_diff(o.vertices, m.v_template), 1e-7);
  EXPECT_LE(haptic::test::max_abs(o.pose_feature), 0.0);
  EXPECT_LE(haptic::test::max_abs_diff(o.joints16, o.j_rest), 1e-7);
  for (int k = 0; k < 21; ++k) {
    if (m.joint_map[k] < 16) continue;
    for (int c = 0; c < 3; ++c)
      EXPECT_EQ(o.joints[k * 3 + c], m.v_template[m.fingertips[m.joint_map[k] - 16] * 3 + c]);
  }
}

TEST(ManoRef, GlobalOrientRotatesRigidlyAboutTheWrist) {
  ManoModel m = synth();
  const std::vector<float> Rg = rotation(0.3, -0.5, 0.8, 1.1);
  std::vector<float> R(16 * 9, 0.f), b = haptic::test::random_floats(10, 11);
  for (int j = 0; j < 16; ++j) R[j * 9] = R[j * 9 + 4] = R[j * 9 + 8] = 1.f;
  ManoRef lbs(m);
  ManoOutput rest = lbs.forward(R.data(), b.data(), 1, true);
  std::copy(Rg.begin(), Rg.end(), R.begin());
  ManoOutput o = lbs.forward(R.data(), b.data(), 1);
  const float* j0 = &rest.j_rest[0];
  double err = 0;
  for (int v = 0; v < m.V; ++v)
    for (int r = 0; r < 3; ++r) {
      double x = j0[r];
      for (int c = 0; c < 3; ++c) x += Rg[r * 3 + c] * (rest.vertices[v * 3 + c] - j0[c]);
      err = std::max(err, std::abs(x - o.vertices[v * 3 + r]));
    }
  EXPECT_LE(err, 1e-6);
}

TEST(ManoRef, BatchItemsAreIndependent) {
  ManoModel m = synth();
  const int N = 5;
  std::vector<float> R(N * 16 * 9), b = haptic::test::random_floats(N * 10, 5);
  for (int n = 0; n < N; ++n)
    for (int j = 0; j < 16; ++j) {
      auto q = rotation(n + 1, j - 3, 2, 0.1 * (n + j));
      std::copy(q.begin(), q.end(), R.begin() + (n * 16 + j) * 9);
    }
  ManoRef lbs(m);
  ManoOutput all = lbs.forward(R.data(), b.data(), N);
  for (int n = 0; n < N; ++n) {
    ManoOutput one = lbs.forward(R.data() + n * 144, b.data() + n * 10, 1);
    std::vector<float> slice(all.vertices.begin() + n * m.V * 3, all.vertices.begin() + (n + 1) * m.V * 3);
    EXPECT_EQ(one.vertices, slice) << "item " << n;
  }
}

TEST(ManoModel, LoadersAgreeAndValidate) {
  const auto arrays = haptic::make_synthetic_hand(2);
  const auto dir = std::filesystem::temp_directory_path() / ("mano_test_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const std::string st = (dir / "m.safetensors").string(), nz = (dir / "m.npz").string();
  haptic::write_safetensors(st, arrays, {});
  ManoModel a = haptic::load_mano(st);
  ManoModel ref = haptic::mano_from_arrays(arrays, "mano.", "mem");
  haptic::write_npz(nz, ref.to_arrays(""));
  ManoModel b = haptic::load_mano(nz);
  EXPECT_EQ(a.v_template, ref.v_template);
  EXPECT_EQ(b.posedirs, ref.posedirs);
  EXPECT_EQ(b.faces, ref.faces);
  EXPECT_EQ(b.joint_map, ref.joint_map);

  auto refuse = [&](haptic::ArrayMap bad, const std::string& expect) {
    try {
      haptic::mano_from_arrays(bad, "mano.", "bad.safetensors");
      ADD_FAILURE() << "accepted a model with " << expect;
    } catch (const haptic::InputError& e) {
      std::printf("refused: %s\n", e.what());
      EXPECT_NE(std::string(e.what()).find(expect), std::string::npos) << e.what();
    }
  };
  auto bad = arrays;
  bad["mano.lbs_weights"].data<float>()[17 * 16 + 3] += 0.01f;
  refuse(bad, "lbs_weights row 17 sums to");
  bad = arrays;
  bad["mano.J_regressor"].data<float>()[5 * 778] += 0.5f;
  refuse(bad, "J_regressor row 5");
  bad = arrays;
  bad["mano.parents"].data<int64_t>()[4] = 9;
  refuse(bad, "parents[4] = 9");
  bad = arrays;
  bad["mano.faces_tensor"].data<int64_t>()[10] = 778;
  refuse(bad, "expected < V = 778");
  bad = arrays;
  bad["mano.extra_joints_idxs"].data<int64_t>()[0] = 900;
  refuse(bad, "fingertip id 900");
  bad = arrays;
  bad["mano.posedirs"].shape = {2334, 135};
  refuse(bad, "'mano.posedirs' has shape (2334, 135)");
  bad = arrays;
  bad.erase("mano.v_template");
  refuse(bad, "v_template");
  std::filesystem::remove_all(dir);
}

}  // namespace
