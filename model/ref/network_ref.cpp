#include "model/ref/network_ref.h"

#include <algorithm>
#include <mutex>

namespace haptic::ref {

void check_window(const ModelConfig& c, const WindowInput& in) {
  if (in.B < 1 || in.T < 1)
    throw InputError("network input: B=" + std::to_string(in.B) + ", T=" + std::to_string(in.T) +
                     ", both must be at least 1");
  if (in.T > c.dec.pos_table_len)
    throw InputError("network input: T=" + std::to_string(in.T) +
                     " frames per clip, the frame encoding has " +
                     std::to_string(c.dec.pos_table_len));
  const size_t want = size_t(in.B) * in.T * 3 * c.image_size * c.image_size;
  auto check = [&](const std::vector<float>& v, const char* name) {
    if (v.size() != want)
      throw InputError("network input: '" + std::string(name) + "' holds " +
                       std::to_string(v.size()) + " values, expected B*T*3*" +
                       std::to_string(c.image_size) + "*" + std::to_string(c.image_size) + " = " +
                       std::to_string(want));
  };
  check(in.img, "img");
  check(in.orig_img, "orig_img");
}

namespace {

// Validated before any stage reads it, so an impossible size fails with its own message.
ModelConfig validated(const ModelConfig& c) {
  c.validate();
  return c;
}

}  // namespace

RefNetwork::RefNetwork(const Weights& w, bool bf16)
    : c_(validated(w.config)), bf16_(bf16), vit_(w, bf16), dec_(w, bf16), heads_(w) {}

NetOutputs RefNetwork::run(const WindowInput& in, bool want_features, const Tap* t) const {
  check_window(c_, in);
  const int N = in.B * in.T, C = c_.vit.embed_dim, L = c_.vit.tokens();
  const std::lock_guard<std::mutex> lock(mu_);  // the stages' workspaces are shared
  const size_t per_set = in.img.size();
  if (images_.size() < 2 * per_set) images_.resize(2 * per_set);
  std::copy(in.img.begin(), in.img.end(), images_.begin());
  std::copy(in.orig_img.begin(), in.orig_img.end(), images_.begin() + per_set);

  // The ViT taps see 2N images; split them into the crop and full-frame halves.
  Tap split;
  if (t && *t)
    split = [&](const std::string& name, const float* data, size_t count) {
      (*t)(name + "_crop", data, count / 2);
      (*t)(name + "_full", data + count / 2, count / 2);
    };
  const FloatBuffer& tokens = vit_.run(images_.data(), 2 * N, t ? &split : nullptr);
  const float* crop = tokens.data();
  const float* full = tokens.data() + size_t(N) * L * C;

  NetOutputs out;
  const std::vector<float> tok = dec_.run(crop, full, L, in.B, in.T, t);
  heads_.run(tok, N, out);
  if (want_features) {
    out.feat_crop = tokens_to_feature_maps(crop, N, L, C);
    out.feat_full = tokens_to_feature_maps(full, N, L, C);
  }
  return out;
}

NetOutputs forward_ref(const Weights& w, const WindowInput& in, bool want_features) {
  return RefNetwork(w).run(in, want_features);
}

}  // namespace haptic::ref
