#include "model/ref/network_ref.h"

#include <algorithm>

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

RefNetwork::RefNetwork(const Weights& w)
    : c_(validated(w.config)), vit_(w), dec_(w), heads_(w) {}

NetOutputs RefNetwork::run(const WindowInput& in, bool want_features, const Tap* t) const {
  check_window(c_, in);
  const int N = in.B * in.T, C = c_.vit.embed_dim, L = c_.vit.tokens();
  const size_t per_set = in.img.size();
  std::vector<float> images(2 * per_set);
  std::copy(in.img.begin(), in.img.end(), images.begin());
  std::copy(in.orig_img.begin(), in.orig_img.end(), images.begin() + per_set);

  // The ViT taps see 2N images; split them into the crop and full-frame halves.
  Tap split;
  if (t && *t)
    split = [&](const std::string& name, const float* data, size_t count) {
      (*t)(name + "_crop", data, count / 2);
      (*t)(name + "_full", data + count / 2, count / 2);
    };
  const std::vector<float> tokens = vit_.run(images.data(), 2 * N, t ? &split : nullptr);
  const float* crop = tokens.data();
  const float* full = tokens.data() + size_t(N) * L * C;

  NetOutputs out;
  const std::vector<float> tok = dec_.run(crop, full, L, in.B, in.T, t);
  heads_.run(tok, N, out);
  if (want_features) {
    // (N, L, C) tokens -> (N, C, gh, gw), the layout of the official feature maps.
    auto to_maps = [&](const float* src, std::vector<float>& dst) {
      dst.resize(size_t(N) * C * L);
      for (int n = 0; n < N; ++n)
        for (int l = 0; l < L; ++l)
          for (int ch = 0; ch < C; ++ch)
            dst[(size_t(n) * C + ch) * L + l] = src[(size_t(n) * L + l) * C + ch];
    };
    to_maps(crop, out.feat_crop);
    to_maps(full, out.feat_full);
  }
  return out;
}

NetOutputs forward_ref(const Weights& w, const WindowInput& in, bool want_features) {
  return RefNetwork(w).run(in, want_features);
}

}  // namespace haptic::ref
