#include "model/network.h"

#include "model/network_vk.h"
#include "model/ref/gemm.h"
#include "model/ref/gemm_bf16.h"
#include "model/ref/mano_ref.h"
#include "model/ref/network_ref.h"

#include <thread>

namespace haptic {

Backend parse_backend(const std::string& s) {
  if (s == "cpu") return Backend::Cpu;
  if (s == "vulkan") return Backend::Vulkan;
  throw InputError("--backend: '" + s + "' is not a backend (expected vulkan or cpu)");
}

const char* backend_name(Backend b) { return b == Backend::Cpu ? "cpu" : "vulkan"; }

Precision parse_precision(const std::string& s) {
  if (s == "f32") return Precision::F32;
  if (s == "f16") return Precision::F16;
  if (s == "bf16") return Precision::Bf16;
  throw InputError("--precision: '" + s + "' is not a precision (expected f32, f16 or bf16)");
}

const char* precision_name(Precision p) {
  switch (p) {
    case Precision::F16: return "f16";
    case Precision::Bf16: return "bf16";
    case Precision::F32: break;
  }
  return "f32";
}

void check_precision(Backend b, Precision p) {
  if (b == Backend::Cpu && p == Precision::F16)
    throw InputError("--precision f16 (--f16) with --backend cpu: the CPU path has no fp16 "
                     "arithmetic (f16 is the Vulkan backend's fp16 weights); use --precision f32 "
                     "or bf16 on the CPU, or --backend vulkan");
  if (b == Backend::Vulkan && p == Precision::Bf16)
    throw InputError("--precision bf16 with --backend vulkan: the Vulkan backend has no bf16 path; "
                     "use --precision f32 or f16 there, or --backend cpu");
}

namespace {
class NetworkCpu : public Network {
 public:
  NetworkCpu(const Weights& w, const ManoModel* mano, bool bf16) : net_(w, bf16) {
    if (mano) mano_ = std::make_unique<ref::ManoRef>(*mano);
  }
  const ModelConfig& config() const override { return net_.config(); }
  NetOutputs run(const WindowInput& in, bool want_features) override {
    NetOutputs out = net_.run(in, want_features);
    if (mano_) {
      const int N = out.N, J = config().dec.npose / 6;
      std::vector<float> R(size_t(N) * J * 9);
      for (int n = 0; n < N; ++n) {
        std::copy_n(out.global_orient.begin() + size_t(n) * 9, 9, R.begin() + size_t(n) * J * 9);
        std::copy_n(out.hand_pose.begin() + size_t(n) * (J - 1) * 9, size_t(J - 1) * 9,
                    R.begin() + size_t(n) * J * 9 + 9);
      }
      auto m = mano_->forward(R.data(), out.betas.data(), N);
      out.pred_vertices = std::move(m.vertices);
      out.pred_keypoints_3d = std::move(m.joints);
      fill_keypoints_2d(out, config().focal_length, config().image_size);
    }
    return out;
  }
  std::string device_name() const override {
    if (!net_.bf16()) return "cpu (" + ref::gemm_description() + ")";
    return "cpu (bf16 products on " + std::string(ref::bf16_gemm_name(ref::bf16_gemm())) + ", " +
           ref::gemm_description() + ")";
  }

 private:
  ref::RefNetwork net_;
  std::unique_ptr<ref::ManoRef> mano_;
};
}  // namespace

std::unique_ptr<Network> make_network(const Weights& w, const NetworkOptions& o,
                                      const ManoModel* mano) {
  if (mano && mano->J * 6 != w.config.dec.npose)
    throw InputError(mano->source + ": the hand model has " + std::to_string(mano->J) +
                     " joints, the network predicts " + std::to_string(w.config.dec.npose / 6));
  if (mano && mano->nb != w.config.dec.nbetas)
    throw InputError(mano->source + ": the hand model has " + std::to_string(mano->nb) +
                     " shape coefficients, the network predicts " + std::to_string(w.config.dec.nbetas));
  const Precision p = o.f16_weights ? Precision::F16 : o.precision;
  if (o.f16_weights && o.precision == Precision::Bf16)
    throw InputError("--precision: f16 weights and bf16 asked for at once (expected one precision)");
  check_precision(o.backend, p);
  if (o.backend == Backend::Cpu) return std::make_unique<NetworkCpu>(w, mano, p == Precision::Bf16);
  NetworkOptions vo = o;
  vo.f16_weights = p == Precision::F16;
  return std::make_unique<NetworkVk>(w, vo, mano);
}

std::optional<ManoModel> mano_from_weights(const Weights& w) {
  if (!w.has("mano.v_template")) return std::nullopt;
  return mano_from_arrays(w.tensors, "mano.", w.source);
}

}  // namespace haptic
