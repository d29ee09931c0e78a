#include "model/network_vk.h"

#include "model/ref/network_ref.h"

namespace haptic {

NetworkVk::NetworkVk(const Weights& w, const NetworkOptions& o, const ManoModel* mano) : c_(w.config) {
  dev_ = std::make_unique<ops::Device>(o.device);
  dev_->rec().set_profiling(o.profile);
  // Smaller blocks than the default: the weights never change, and the last block's unused
  // tail is what they hold beyond their size.
  weights_ = std::make_unique<hvk::Arena>(dev_->ctx(), VkDeviceSize{64} << 20);
  acts_ = std::make_unique<hvk::Arena>(dev_->ctx());
  VkWeightLoader load(w, *dev_, *weights_, o.f16_weights);
  vit_ = std::make_unique<VitVk>(c_, load);
  dec_ = std::make_unique<DecoderVk>(c_, load);
  const auto& d = c_.dec;
  std::vector<float> init;
  for (auto [key, n] : {std::pair{"init_hand_pose", d.npose}, {"init_betas", d.nbetas},
                        {"init_cam", d.ncam}, {"init_aux", d.aux_dim}}) {
    auto v = load.host(std::string("mano_head.") + key, {1, n});
    init.insert(init.end(), v.begin(), v.end());
  }
  readout_ = load.stacked({"mano_head.decpose", "mano_head.decshape", "mano_head.deccam",
                           "mano_head.decaux"},
                          {d.npose, d.nbetas, d.ncam, d.aux_dim}, d.dim, init);
  if (mano) mano_ = std::make_unique<ManoVk>(*mano, *dev_, *weights_);
}

// With the profile where it is not the device's own (HAPTIC_VK_PROFILE, HAPTIC_VK_DISABLE), so a
// summary says which choices produced its numbers.
std::string NetworkVk::device_name() const {
  const auto& info = dev_->ctx().info();
  return info.profile == "native" ? info.name : info.name + " (profile " + info.profile + ")";
}

Network::DeviceMemory NetworkVk::device_memory() const {
  return {weights_->bytes_used(), acts_->bytes_used() + dev_->arena().bytes_used(),
          weights_->bytes_reserved() + acts_->bytes_reserved() + dev_->arena().bytes_reserved()};
}

const std::vector<hvk::DispatchTiming>& NetworkVk::last_timings() const { return dev_->rec().timings(); }

NetOutputs NetworkVk::run(const WindowInput& in, bool want_features) {
  ref::check_window(c_, in);
  const int N = in.B * in.T, C = c_.vit.embed_dim, L = c_.vit.tokens(), S = c_.image_size;
  const auto& d = c_.dec;
  const int J = d.npose / 6, R = readout_.out;
  const size_t per_set = size_t(N) * 3 * S * S;
  acts_->reset();

  hvk::Slice images = acts_->alloc(2 * per_set * sizeof(float));
  dev_->xfer().upload(images.sub(0, per_set * sizeof(float)), in.img.data(), per_set * sizeof(float));
  dev_->xfer().upload(images.sub(per_set * sizeof(float), per_set * sizeof(float)),
                      in.orig_img.data(), per_set * sizeof(float));
  hvk::Slice heads = acts_->alloc(size_t(N) * R * sizeof(float));
  hvk::Slice rot = acts_->alloc(size_t(N) * J * 9 * sizeof(float));

  ops::Gpu& g = dev_->gpu();
  g.rec.begin();
  struct AbandonUnlessSubmitted {  // a failure mid-recording leaves the recorder usable
    hvk::Recorder& rec;
    bool done = false;
    ~AbandonUnlessSubmitted() {
      if (!done) rec.abandon();
    }
  } guard{g.rec};
  hvk::Slice tokens = vit_->record(g, *acts_, images, 2 * N);
  const size_t half = size_t(N) * L * C * sizeof(float);
  hvk::Slice crop = tokens.sub(0, half), full = tokens.sub(half, half);
  hvk::Slice tok = dec_->record(g, *acts_, crop, full, in.B, in.T, L);
  record_linear(g, readout_, tok, heads, N, ref::Act::None, {}, "readout");
  ops::rot6d(g, heads, rot, uint32_t(N * J), uint32_t(J), uint32_t(R));
  ManoVk::Out hand;
  if (mano_) hand = mano_->record(g, *acts_, rot, 0, heads, uint32_t(d.npose), uint32_t(R), N);
  guard.done = true;
  g.rec.submit();

  NetOutputs out;
  out.N = N;
  out.token_out = dev_->download(tok, size_t(N) * d.dim);
  auto h = dev_->download(heads, size_t(N) * R);
  auto r = dev_->download(rot, size_t(N) * J * 9);
  auto cols = [&](int first, int n) {
    std::vector<float> v(size_t(N) * n);
    for (int i = 0; i < N; ++i)
      std::copy_n(h.begin() + size_t(i) * R + first, n, v.begin() + size_t(i) * n);
    return v;
  };
  out.pred_hand_pose_6d = cols(0, d.npose);
  out.betas = cols(d.npose, d.nbetas);
  out.pred_cam = cols(d.npose + d.nbetas, d.ncam);
  out.pred_depth = cols(d.npose + d.nbetas + d.ncam, d.aux_dim);
  out.global_orient.resize(size_t(N) * 9);
  out.hand_pose.resize(size_t(N) * (J - 1) * 9);
  for (int i = 0; i < N; ++i) {
    const float* ri = r.data() + size_t(i) * J * 9;
    std::copy(ri, ri + 9, out.global_orient.begin() + size_t(i) * 9);
    std::copy(ri + 9, ri + size_t(J) * 9, out.hand_pose.begin() + size_t(i) * (J - 1) * 9);
  }
  fill_camera_translations(out, c_.focal_length, c_.image_size, d.aux_dim);
  if (mano_) {
    const ManoModel& m = mano_->model();
    out.pred_vertices = dev_->download(hand.vertices, size_t(N) * m.V * 3);
    out.pred_keypoints_3d = dev_->download(hand.joints, size_t(N) * m.num_out_joints() * 3);
    fill_keypoints_2d(out, c_.focal_length, c_.image_size);
  }
  if (want_features) {
    auto t = dev_->download(tokens, size_t(2) * N * L * C);
    out.feat_crop = tokens_to_feature_maps(t.data(), N, L, C);
    out.feat_full = tokens_to_feature_maps(t.data() + size_t(N) * L * C, N, L, C);
  }
  return out;
}

}  // namespace haptic
