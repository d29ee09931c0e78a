// `haptic mano`: the MANO layer alone on given rotations and betas (SPEC §2, §5), for checking
// a hand-model file or the LBS backends against a reference.
#include "host/backend_choice.h"
#include "host/command.h"
#include "model/io/npz.h"
#include "model/mano/mano_model.h"
#include "model/mano_vk.h"
#include "model/ops/device.h"
#include "model/ref/mano_ref.h"

#include <algorithm>
#include <memory>
#include <string>

namespace haptic {

namespace {

ref::ManoOutput run_vulkan(const ManoModel& m, const std::vector<float>& R, const std::vector<float>& betas,
                           int N) {
  ops::Device dev;
  hvk::Arena weights{dev.ctx()}, acts{dev.ctx()};
  ManoVk mano(m, dev, weights);
  const hvk::Slice r = dev.upload(R), b = dev.upload(betas);
  dev.rec().begin();
  const ManoVk::Out o = mano.record(dev.gpu(), acts, r, 0, b, 0, uint32_t(m.nb), N);
  dev.rec().submit();
  ref::ManoOutput out;
  out.N = N;
  out.vertices = dev.download(o.vertices, size_t(N) * m.V * 3);
  out.joints = dev.download(o.joints, size_t(N) * m.num_out_joints() * 3);
  return out;
}

void run_mano(const std::string& mano_path, const std::string& in_path, const std::string& out_path,
              const std::string& backend) {
  const ManoModel model = load_mano(mano_path);
  const ArrayMap in = read_npz(in_path);
  const Array& go = require(in, "global_orient", {-1, 1, 3, 3}, in_path);
  const int64_t N = go.dim(0);
  const Array& hp = require(in, "hand_pose", {N, model.J - 1, 3, 3}, in_path);
  const Array& be = require(in, "betas", {N, model.nb}, in_path);

  std::vector<float> R(size_t(N) * model.J * 9);
  const std::vector<float> g = go.to_f32(), h = hp.to_f32();
  for (int64_t n = 0; n < N; ++n) {
    std::copy_n(&g[n * 9], 9, &R[size_t(n) * model.J * 9]);
    std::copy_n(&h[size_t(n) * (model.J - 1) * 9], size_t(model.J - 1) * 9, &R[size_t(n) * model.J * 9 + 9]);
  }
  std::string chosen = backend;
  resolve_backend(chosen, -1, false);
  const ref::ManoOutput o = chosen == "vulkan" ? run_vulkan(model, R, be.to_f32(), int(N))
                                                : ref::ManoRef(model).forward(R.data(), be.to_f32().data(), int(N));
  ArrayMap out;
  out["vertices"] = Array::f32({N, model.V, 3}, o.vertices);
  out["joints"] = Array::f32({N, model.num_out_joints(), 3}, o.joints);
  write_npz(out_path, out);
}

struct Opts {
  std::string mano, in, out, backend = "auto";
};

const Command kMano("mano", [](CLI::App& app) {
  auto* c = app.add_subcommand("mano", "MANO alone on given rotations and betas");
  auto o = std::make_shared<Opts>();
  c->add_option("--mano", o->mano, "hand model: MANO pickle, safetensors with mano.*, or npz")->required();
  c->add_option("--inputs", o->in, "npz with global_orient (N,1,3,3), hand_pose (N,15,3,3), betas (N,10)")
      ->required();
  c->add_option("--out", o->out, "npz to write: vertices (N,778,3), joints (N,21,3)")->required();
  c->add_option("--backend", o->backend, kBackendHelp)->check(CLI::IsMember({"auto", "vulkan", "cpu"}));
  c->callback([o] { run_mano(o->mano, o->in, o->out, o->backend); });
});

}  // namespace

}  // namespace haptic
