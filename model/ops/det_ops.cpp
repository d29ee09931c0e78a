// The detector graphs' operators besides the convolutions (kernels/det_elementwise.comp,
// max_pool.comp, pad_nhwc.comp, resize_bilinear.comp, mean_hw.comp, concat_rows.comp). Each
// takes the vec4 variant where the channel count (or length) is a multiple of 4.
#include "model/ops/detector_ops.h"

#include <algorithm>
#include <stdexcept>
#include <string>

namespace haptic::ops {

namespace {

constexpr uint32_t kLocal = 256;  // preferred; Gpu::local_1d fits it to the device

void need(const Slice& s, size_t bytes, const char* what, const char* label) {
  if (!s || s.size < bytes)
    throw std::invalid_argument(std::string(label) + ": " + what + " buffer holds " +
                                std::to_string(s ? s.size : 0) + " bytes, " +
                                std::to_string(bytes) + " needed");
}

std::string dims(ref::Nhwc s) {
  return std::to_string(s.n) + "x" + std::to_string(s.h) + "x" + std::to_string(s.w) + "x" +
         std::to_string(s.c);
}

enum EwOp : uint32_t { kPrelu = 0, kAdd = 1, kLogistic = 2, kAct = 3 };

void elementwise(Gpu& g, EwOp op, Activation act, const Slice& a, const Slice& b, const Slice& y,
                 size_t n, size_t c, const char* label) {
  if (n == 0) throw std::invalid_argument(std::string(label) + ": no elements");
  need(a, n * 4, "input", label);
  need(y, n * 4, "output", label);
  if (op == kAdd) need(b, n * 4, "second input", label);
  if (op == kPrelu) need(b, c * 4, "alpha", label);
  const bool v4 = n % 4 == 0 && (op != kPrelu || c % 4 == 0);
  const uint32_t d = v4 ? 4 : 1;
  struct {
    uint32_t n, c;
  } push{uint32_t(n / d), uint32_t(c ? c / d : 1)};
  const hvk::Pipeline& p = g.pipeline(v4 ? "det_elementwise_v4" : "det_elementwise", 3,
                                      sizeof(push), {g.local_1d(kLocal), op, static_cast<uint32_t>(act)});
  g.dispatch_1d(p, {hvk::in(a), hvk::in(b ? b : g.dummy), hvk::out(y)}, &push, sizeof(push), n / d,
                g.local_1d(kLocal), label);
}

// TFLite's SAME/VALID padding, as in conv.cpp.
std::pair<int, int> axis(int in, int k, int s, tflite::Padding p) {
  if (p == tflite::Padding::Valid) return {(in - k) / s + 1, 0};
  const int out = (in + s - 1) / s;
  return {out, std::max((out - 1) * s + k - in, 0) / 2};
}

}  // namespace

void prelu(Gpu& g, const Slice& x, const Slice& alpha, const Slice& y, size_t pixels, int c,
           const char* label) {
  if (c <= 0) throw std::invalid_argument(std::string(label) + ": no channels");
  elementwise(g, kPrelu, Activation::None, x, alpha, y, pixels * size_t(c), size_t(c), label);
}

void add_act(Gpu& g, const Slice& a, const Slice& b, const Slice& y, size_t n, Activation act,
             const char* label) {
  elementwise(g, kAdd, act, a, b, y, n, 0, label);
}

void activation(Gpu& g, const Slice& x, const Slice& y, size_t n, Activation act, const char* label) {
  elementwise(g, kAct, act, x, Slice{}, y, n, 0, label);
}

void logistic(Gpu& g, const Slice& x, const Slice& y, size_t n, const char* label) {
  elementwise(g, kLogistic, Activation::None, x, Slice{}, y, n, 0, label);
}

void max_pool2d(Gpu& g, const Slice& x, ref::Nhwc xs, const Slice& y, ref::Nhwc ys,
                const ref::Window& win, const char* label) {
  if (win.kh <= 0 || win.kw <= 0 || win.stride_h <= 0 || win.stride_w <= 0 || xs.size() == 0)
    throw std::invalid_argument(std::string(label) + ": empty input or window");
  const auto [oh, pt] = axis(xs.h, win.kh, win.stride_h, win.padding);
  const auto [ow, pl] = axis(xs.w, win.kw, win.stride_w, win.padding);
  if (ys.n != xs.n || ys.h != oh || ys.w != ow || ys.c != xs.c || oh <= 0 || ow <= 0)
    throw std::invalid_argument(std::string(label) + ": output " + dims(ys) +
                                " does not follow from input " + dims(xs));
  need(x, xs.size() * 4, "input", label);
  need(y, ys.size() * 4, "output", label);
  const bool v4 = xs.c % 4 == 0;
  const uint32_t cv = v4 ? xs.c / 4 : xs.c;
  struct {
    uint32_t N, H, W, CV, OH, OW, KH, KW, SH, SW, PT, PL;
  } push{uint32_t(xs.n), uint32_t(xs.h), uint32_t(xs.w), cv, uint32_t(oh), uint32_t(ow),
         uint32_t(win.kh), uint32_t(win.kw), uint32_t(win.stride_h), uint32_t(win.stride_w),
         uint32_t(pt), uint32_t(pl)};
  const hvk::Pipeline& p = g.pipeline(v4 ? "max_pool_v4" : "max_pool", 2, sizeof(push),
                                      {g.local_1d(kLocal), static_cast<uint32_t>(win.act)});
  g.dispatch_1d(p, {hvk::in(x), hvk::out(y)}, &push, sizeof(push), uint64_t(ys.size()) / (v4 ? 4 : 1),
                g.local_1d(kLocal), label);
}

void pad(Gpu& g, const Slice& x, ref::Nhwc xs, const Slice& y, ref::Nhwc ys, const int pads[4][2],
         const char* label) {
  const int xd[4] = {xs.n, xs.h, xs.w, xs.c}, yd[4] = {ys.n, ys.h, ys.w, ys.c};
  for (int d = 0; d < 4; ++d)
    if (pads[d][0] < 0 || pads[d][1] < 0 || yd[d] != xd[d] + pads[d][0] + pads[d][1])
      throw std::invalid_argument(std::string(label) + ": output " + dims(ys) + " is not input " +
                                  dims(xs) + " plus non-negative paddings on axis " + std::to_string(d));
  need(x, xs.size() * 4, "input", label);
  need(y, ys.size() * 4, "output", label);
  const bool v4 = xs.c % 4 == 0 && ys.c % 4 == 0 && pads[3][0] % 4 == 0;
  const uint32_t d = v4 ? 4 : 1;
  struct {
    uint32_t xn, xh, xw, xc, yn, yh, yw, yc, bn, bh, bw, bc;
  } push{uint32_t(xs.n), uint32_t(xs.h), uint32_t(xs.w), uint32_t(xs.c / d),
         uint32_t(ys.n), uint32_t(ys.h), uint32_t(ys.w), uint32_t(ys.c / d),
         uint32_t(pads[0][0]), uint32_t(pads[1][0]), uint32_t(pads[2][0]), uint32_t(pads[3][0] / d)};
  const hvk::Pipeline& p = g.pipeline(v4 ? "pad_nhwc_v4" : "pad_nhwc", 2, sizeof(push), {g.local_1d(kLocal)});
  g.dispatch_1d(p, {hvk::in(x), hvk::out(y)}, &push, sizeof(push), ys.size() / d, g.local_1d(kLocal), label);
}

void resize_bilinear(Gpu& g, const Slice& x, ref::Nhwc xs, const Slice& y, ref::Nhwc ys,
                     bool align_corners, bool half_pixel_centers, const char* label) {
  if (xs.size() == 0 || ys.size() == 0 || ys.n != xs.n || ys.c != xs.c)
    throw std::invalid_argument(std::string(label) + ": output " + dims(ys) +
                                " must keep the batch and channels of input " + dims(xs));
  if (align_corners && half_pixel_centers)
    throw std::invalid_argument(std::string(label) + ": align_corners and half_pixel_centers together");
  need(x, xs.size() * 4, "input", label);
  need(y, ys.size() * 4, "output", label);
  // TFLite: scale = in / out, or (in − 1) / (out − 1) with align_corners and out > 1, in float.
  auto scale = [&](int in, int out) {
    return align_corners && out > 1 ? float(in - 1) / float(out - 1) : float(in) / float(out);
  };
  const bool v4 = xs.c % 4 == 0;
  struct {
    uint32_t N, H, W, CV, OH, OW;
    float sh, sw;
    uint32_t half_pixel;
  } push{uint32_t(xs.n), uint32_t(xs.h), uint32_t(xs.w), uint32_t(v4 ? xs.c / 4 : xs.c),
         uint32_t(ys.h), uint32_t(ys.w), scale(xs.h, ys.h), scale(xs.w, ys.w),
         half_pixel_centers ? 1u : 0u};
  const hvk::Pipeline& p =
      g.pipeline(v4 ? "resize_bilinear_v4" : "resize_bilinear", 2, sizeof(push), {g.local_1d(kLocal)});
  g.dispatch_1d(p, {hvk::in(x), hvk::out(y)}, &push, sizeof(push), ys.size() / (v4 ? 4 : 1), g.local_1d(kLocal),
                label);
}

void mean_hw(Gpu& g, const Slice& x, ref::Nhwc xs, const Slice& y, const char* label) {
  if (xs.size() == 0) throw std::invalid_argument(std::string(label) + ": empty input");
  need(x, xs.size() * 4, "input", label);
  need(y, size_t(xs.n) * xs.c * 4, "output", label);
  const bool v4 = xs.c % 4 == 0;
  struct {
    uint32_t N, HW, CV;
  } push{uint32_t(xs.n), uint32_t(xs.h * xs.w), uint32_t(v4 ? xs.c / 4 : xs.c)};
  const hvk::Pipeline& p = g.pipeline(v4 ? "mean_hw_v4" : "mean_hw", 2, sizeof(push), {64u});
  const uint64_t n = uint64_t(push.N) * push.CV;
  g.rec.dispatch(p, {hvk::in(x), hvk::out(y)}, &push, sizeof(push), uint32_t((n + 63) / 64), 1, 1,
                 label);
}

void concat_part(Gpu& g, const Slice& x, size_t outer, size_t inner, const Slice& y, size_t ldy,
                 size_t off, const char* label) {
  if (outer == 0 || inner == 0 || off + inner > ldy)
    throw std::invalid_argument(std::string(label) + ": columns [" + std::to_string(off) + ", " +
                                std::to_string(off + inner) + ") do not fit rows of " +
                                std::to_string(ldy));
  need(x, outer * inner * 4, "input", label);
  need(y, outer * ldy * 4, "output", label);
  const bool v4 = inner % 4 == 0 && ldy % 4 == 0 && off % 4 == 0;
  const uint32_t d = v4 ? 4 : 1;
  struct {
    uint32_t outer, inner, ldy, off;
  } push{uint32_t(outer), uint32_t(inner / d), uint32_t(ldy / d), uint32_t(off / d)};
  const hvk::Pipeline& p = g.pipeline(v4 ? "concat_rows_v4" : "concat_rows", 2, sizeof(push), {g.local_1d(kLocal)});
  // The hazard tracker sees the whole of y written; concatenation parts write disjoint columns,
  // which costs at most a barrier between parts.
  g.dispatch_1d(p, {hvk::in(x), hvk::out(y)}, &push, sizeof(push), outer * inner / d, g.local_1d(kLocal), label);
}

}  // namespace haptic::ops
