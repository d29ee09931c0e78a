#include "model/mano_vk.h"

#include "model/ops/kernel_self_check.h"
#include "model/ref/mano_ref.h"

#include <algorithm>
#include <cstdlib>
#include <string>
#include <vector>

namespace haptic {

namespace {
constexpr int kMaxJoints = 64;  // J_MAX of kernels/mano_pose.comp

hvk::Slice put(ops::Device& dev, hvk::Arena& a, const void* data, size_t bytes) {
  hvk::Slice s = a.alloc(bytes);
  dev.xfer().upload(s, data, bytes);
  return s;
}
template <class T>
hvk::Slice put(ops::Device& dev, hvk::Arena& a, const std::vector<T>& v) {
  return put(dev, a, v.data(), v.size() * sizeof(T));
}

struct PosePush { uint32_t N, J, nb, r_off, b_off, ldb, ldf; };
struct SkinPush { uint32_t N, V, J, nb, b_off, ldb; };
struct SkinLpPush { uint32_t N, V, J, nb, b_off, ldb, P4; };
// TN (items) and TV (vertices) of kernels/mano_skin_lp.comp's block. Measured on lavapipe,
// 512 hands, % of the FMA-peak shader (load 8-12, one run each): 8×1 3.0, 8×4 5.3-6.4,
// 4×4 4.7, 8×8 7.1-8.7, 8×16 7.0, 16×4 5.4, 16×8 11.9. With the inputs read as texels, 16×8:
// 4.1 -> 15.0 GFLOP/s, 5.1 -> 17.3 % (same machine, old build then new, idle).
constexpr uint32_t kSkinItems = 16, kSkinVerts = 8;
struct GatherPush { uint32_t N, V, J, K; };
}  // namespace

ManoVk::ManoVk(const ManoModel& m, ops::Device& dev, hvk::Arena& w) : m_(m) {
  m_.validate();
  if (m_.J > kMaxJoints)
    throw InputError(m_.source + ": " + std::to_string(m_.J) + " joints; the GPU kernel handles " +
                     std::to_string(kMaxJoints));
  // The joint regression folded into the model (as the CPU path does), so the per-item stage
  // never loops over vertices.
  ref::ManoRef folded(m_);
  std::vector<float> jt(folded.joint_template().begin(), folded.joint_template().end());
  std::vector<float> js(folded.joint_shapedirs().begin(), folded.joint_shapedirs().end());
  j_template_ = put(dev, w, jt);
  j_shapedirs_ = put(dev, w, js.empty() ? std::vector<float>(1, 0.f) : js);
  parents_ = put(dev, w, m_.parents);
  v_template_ = put(dev, w, m_.v_template);
  shapedirs_ = put(dev, w, m_.shapedirs.empty() ? std::vector<float>(1, 0.f) : m_.shapedirs);
  // The generic kernel's layout always: it is also the fallback of a call whose activations
  // the lp kernel cannot bind as texels (record()).
  posedirs_ = put(dev, w, m_.posedirs);
  weights_ = put(dev, w, m_.lbs_weights);
  const char* force = std::getenv("HAPTIC_MANO_KERNEL");
  // Unforced: what the device's self-check let through, where it ran (CPU devices prefer lp).
  lp_ = force ? std::string(force) == "lp" : ops::checked_mano_lp(dev.ctx().info(), dev.ctx().info().cpu_kernels);
  const uint32_t P = m_.P();
  p4_ = (P + 3) / 4 * 4;
  if (lp_) {
    // (P, 3V) -> (V, 3, P4), zero-padded: each vertex coordinate's directions contiguous.
    const size_t V3 = size_t(m_.V) * 3;
    std::vector<float> pd(std::max<size_t>(V3 * p4_, 1), 0.f);
    for (size_t k = 0; k < P; ++k)
      for (size_t col = 0; col < V3; ++col) pd[col * p4_ + k] = m_.posedirs[k * V3 + col];
    posedirs_lp_ = put(dev, w, pd);
    // MANO's 778 vertices make 79356 RGBA32F texels of correctives, past the 65536 that
    // SwiftShader (and the spec's minimum) allows: such a model runs the generic kernel.
    const ops::Gpu& g = dev.gpu();
    lp_ = g.texels_fit(posedirs_lp_, 16) && g.texels_fit(v_template_, 4) && g.texels_fit(shapedirs_, 4) &&
          g.texels_fit(weights_, 4);
  }
  joint_map_ = put(dev, w, m_.joint_map);
  tips_ = put(dev, w, m_.fingertips.empty() ? std::vector<int32_t>(1, 0) : m_.fingertips);
}

ManoVk::Out ManoVk::record(ops::Gpu& g, hvk::Arena& acts, const hvk::Slice& R, uint32_t r_off,
                           const hvk::Slice& betas, uint32_t b_off, uint32_t ldb, int N) const {
  const uint32_t V = m_.V, J = m_.J, nb = m_.nb, K = m_.num_out_joints(), P = m_.P();
  const size_t f = sizeof(float);
  Out o;
  hvk::Slice A = acts.alloc(size_t(N) * J * 12 * f);
  // Room for rows of P4 (the lp kernel's) or of P (the generic one's).
  hvk::Slice feat = acts.alloc(std::max<size_t>(size_t(N) * p4_, 1) * f);
  o.joints16 = acts.alloc(size_t(N) * J * 3 * f);
  o.vertices = acts.alloc(size_t(N) * V * 3 * f);
  o.joints = acts.alloc(size_t(N) * K * 3 * f);
  // This call's inputs as texels too (their offsets on the device's texel alignment, their
  // sizes within its texel count), else the generic kernel.
  const bool lp = lp_ && g.texels_fit(betas, 4) && g.texels_fit(feat, 16) && g.texels_fit(A, 16);
  const uint32_t ldf = lp ? p4_ : P;

  PosePush pp{uint32_t(N), J, nb, r_off, b_off, ldb, ldf};
  const auto& pose = g.pipeline("mano_pose", 8, sizeof(pp), {32u});
  g.dispatch_1d(pose, {hvk::in(R), hvk::in(betas), hvk::in(j_template_), hvk::in(j_shapedirs_),
                       hvk::in(parents_), hvk::out(A), hvk::out(o.joints16), hvk::out(feat)},
                &pp, sizeof(pp), uint64_t(N), 32, "mano pose");
  if (lp) {
    SkinLpPush sp{uint32_t(N), V, J, nb, b_off, ldb, p4_};
    const uint32_t tn = kSkinItems, tv = kSkinVerts;
    // Every input as texels (kernels/mano_skin_lp.comp): R32F for the float arrays, RGBA32F for
    // the vec4 ones.
    const auto& skin = g.pipeline("mano_skin_lp", 8, sizeof(sp), {8u, tn, tv}, 0b1111111u);
    const uint64_t blocks = (uint64_t(N) + tn - 1) / tn * ((V + tv - 1) / tv);
    constexpr VkFormat kF = VK_FORMAT_R32_SFLOAT, kV4 = VK_FORMAT_R32G32B32A32_SFLOAT;
    g.dispatch_1d(skin, {hvk::in_texels(betas, kF), hvk::in_texels(feat, kV4), hvk::in_texels(A, kV4),
                         hvk::in_texels(v_template_, kF), hvk::in_texels(shapedirs_, kF),
                         hvk::in_texels(posedirs_lp_, kV4), hvk::in_texels(weights_, kF), hvk::out(o.vertices)},
                  &sp, sizeof(sp), blocks, 8, "mano skin");
  } else {
    SkinPush sp{uint32_t(N), V, J, nb, b_off, ldb};
    const auto& skin = g.pipeline("mano_skin", 8, sizeof(sp), {64u});
    g.dispatch_1d(skin, {hvk::in(betas), hvk::in(feat), hvk::in(A), hvk::in(v_template_),
                         hvk::in(shapedirs_), hvk::in(posedirs_), hvk::in(weights_), hvk::out(o.vertices)},
                  &sp, sizeof(sp), uint64_t(N) * V, 64, "mano skin");
  }
  GatherPush gp{uint32_t(N), V, J, K};
  const auto& gather = g.pipeline("mano_gather", 5, sizeof(gp), {64u});
  g.dispatch_1d(gather, {hvk::in(o.joints16), hvk::in(o.vertices), hvk::in(joint_map_),
                         hvk::in(tips_), hvk::out(o.joints)},
                &gp, sizeof(gp), uint64_t(N) * K, 64, "mano joints");
  return o;
}

}  // namespace haptic
