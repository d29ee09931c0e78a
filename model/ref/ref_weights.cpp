#include "model/ref/ref_weights.h"

namespace haptic::ref {

namespace {

std::string shape_str(const std::vector<int64_t>& s) {
  std::string r = "(";
  for (size_t i = 0; i < s.size(); ++i) r += (i ? ", " : "") + std::to_string(s[i]);
  return r + (s.size() == 1 ? ",)" : ")");
}

// The tensor `key`, after the shape check take() documents.
const Array& checked(const Weights& w, const std::string& key, const std::vector<int64_t>& shape) {
  const auto it = w.tensors.find(key);
  if (it == w.tensors.end())
    throw InputError(w.source + ": tensor '" + key + "' is missing (expected shape " +
                     shape_str(shape) + ")");
  const Array& a = it->second;
  if (a.shape != shape)
    throw InputError(w.source + ": tensor '" + key + "' has shape " + a.shape_str() +
                     ", the configuration expects " + shape_str(shape));
  return a;
}

}  // namespace

std::vector<float> take(const Weights& w, const std::string& key,
                        const std::vector<int64_t>& shape) {
  return checked(w, key, shape).to_f32();
}

Linear take_linear(const Weights& w, const std::string& prefix, int out, int in, bool bias) {
  Linear l;
  l.out = out;
  l.in = in;
  // Straight into the huge-page buffer: a detour through a vector would fault in and copy
  // another 2.5 GB at ViT-H.
  const Array& a = checked(w, prefix + ".weight", {out, in});
  l.w.resize(size_t(a.numel()));
  a.to_f32(l.w.data());
  if (bias) l.b = take(w, prefix + ".bias", {out});
  return l;
}

Norm take_norm(const Weights& w, const std::string& prefix, int dim) {
  return Norm{take(w, prefix + ".weight", {dim}), take(w, prefix + ".bias", {dim})};
}

}  // namespace haptic::ref
