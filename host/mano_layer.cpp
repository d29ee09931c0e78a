#include "host/mano_layer.h"

#include "model/io/npz.h"
#include "model/mano_vk.h"
#include "model/ops/device.h"
#include "model/ref/mano_ref.h"

#include <algorithm>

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

}  // namespace

ManoInputs mano_inputs(const ManoModel& model, const ArrayMap& in, const std::string& where) {
  const Array& go = require(in, "global_orient", {-1, 1, 3, 3}, where);
  const int64_t N = go.dim(0);
  const Array& hp = require(in, "hand_pose", {N, model.J - 1, 3, 3}, where);
  const Array& be = require(in, "betas", {N, model.nb}, where);
  ManoInputs m;
  m.N = N;
  m.R.resize(size_t(N) * model.J * 9);
  const std::vector<float> g = go.to_f32(), h = hp.to_f32();
  for (int64_t n = 0; n < N; ++n) {
    std::copy_n(&g[n * 9], 9, &m.R[size_t(n) * model.J * 9]);
    std::copy_n(&h[size_t(n) * (model.J - 1) * 9], size_t(model.J - 1) * 9, &m.R[size_t(n) * model.J * 9 + 9]);
  }
  m.betas = be.to_f32();
  return m;
}

ArrayMap run_mano_layer(const ManoModel& model, const ManoInputs& in, const std::string& backend) {
  const int N = int(in.N);
  const ref::ManoOutput o = backend == "vulkan" ? run_vulkan(model, in.R, in.betas, N)
                                                : ref::ManoRef(model).forward(in.R.data(), in.betas.data(), N);
  ArrayMap out;
  out["vertices"] = Array::f32({in.N, model.V, 3}, o.vertices);
  out["joints"] = Array::f32({in.N, model.num_out_joints(), 3}, o.joints);
  return out;
}

}  // namespace haptic
