#include "model/ref/ref_weights.h"

namespace haptic::ref {

std::vector<float> take(const Weights& w, const std::string& key,
                        const std::vector<int64_t>& shape) {
  return w.get(key, shape).to_f32();
}

Linear take_linear(const Weights& w, const std::string& prefix, int out, int in, bool bias) {
  Linear l;
  l.out = out;
  l.in = in;
  // Straight into the huge-page buffer: a detour through a vector would fault in and copy
  // another 2.5 GB at ViT-H.
  const Array& a = w.get(prefix + ".weight", {out, in});
  l.w.resize(size_t(a.numel()));
  a.to_f32(l.w.data());
  if (bias) l.b = take(w, prefix + ".bias", {out});
  return l;
}

Norm take_norm(const Weights& w, const std::string& prefix, int dim) {
  return Norm{take(w, prefix + ".weight", {dim}), take(w, prefix + ".bias", {dim})};
}

}  // namespace haptic::ref
