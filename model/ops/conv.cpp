// CONV_2D and DEPTHWISE_CONV_2D of the detector graphs (kernels/conv2d_lp.comp,
// conv2d_tiled.comp, depthwise.comp).
#include "model/ops/detector_ops.h"
#include "model/ops/kernel_self_check.h"

#include <algorithm>
#include <stdexcept>
#include <string>

namespace haptic::ops {

namespace {

struct ConvPush {
  uint32_t N, H, W, I, OH, OW, O, KH, KW, SH, SW, PT, PL;
};
struct DwPush {
  uint32_t N, H, W, CV, OH, OW, KH, SH, PT, PL;
};

std::string dims(ref::Nhwc s) {
  return std::to_string(s.n) + "x" + std::to_string(s.h) + "x" + std::to_string(s.w) + "x" +
         std::to_string(s.c);
}

// TFLite's padding of one axis (see model/ref/conv_ref.h), computed here on its own so that the
// twin tests compare two independent derivations.
struct Axis {
  int out, before;
};
Axis axis(int in, int k, int s, tflite::Padding p) {
  if (p == tflite::Padding::Valid) return {(in - k) / s + 1, 0};
  const int out = (in + s - 1) / s;
  return {out, std::max((out - 1) * s + k - in, 0) / 2};
}

void need(const Slice& s, size_t bytes, const char* what, const char* label) {
  if (!s || s.size < bytes)
    throw std::invalid_argument(std::string(label) + ": " + what + " buffer holds " +
                                std::to_string(s ? s.size : 0) + " bytes, " +
                                std::to_string(bytes) + " needed");
}

// Spatial output and padding, checked against ys.
std::pair<Axis, Axis> window(const ref::Nhwc& xs, const ref::Nhwc& ys, const ref::Window& w,
                             const char* label) {
  if (w.kh <= 0 || w.kw <= 0 || w.stride_h <= 0 || w.stride_w <= 0 || xs.size() == 0)
    throw std::invalid_argument(std::string(label) + ": empty input or window");
  const Axis h = axis(xs.h, w.kh, w.stride_h, w.padding), x = axis(xs.w, w.kw, w.stride_w, w.padding);
  if (h.out <= 0 || x.out <= 0 || ys.n != xs.n || ys.h != h.out || ys.w != x.out)
    throw std::invalid_argument(std::string(label) + ": output " + dims(ys) + " does not follow from input " +
                                dims(xs) + " and a " + std::to_string(w.kh) + "x" + std::to_string(w.kw) +
                                " window of stride " + std::to_string(w.stride_h) + "x" +
                                std::to_string(w.stride_w));
  return {h, x};
}

void check_epilogue(const Epilogue& ep, const ref::Nhwc& ys, const char* label) {
  if (ep.bias) need(ep.bias, size_t(ys.c) * 4, "bias", label);
  if (ep.alpha) need(ep.alpha, size_t(ys.c) * 4, "alpha", label);
  if (ep.res) need(ep.res, ys.size() * 4, "residual", label);
}

uint32_t act_id(Activation a) { return static_cast<uint32_t>(a); }

// Workgroup rows past the y limit spill into z.
std::pair<uint32_t, uint32_t> rows_yz(const Gpu& g, uint64_t rows) {
  const uint64_t ly = g.ctx.limits().maxComputeWorkGroupCount[1];
  const uint64_t gy = std::max<uint64_t>(std::min(rows, ly), 1);
  return {static_cast<uint32_t>(gy), static_cast<uint32_t>((rows + gy - 1) / gy)};
}

}  // namespace

ConvKernel conv_family(const hvk::DeviceInfo& d, ConvKernel requested) {
  if (requested != ConvKernel::Auto) return requested;
  // What the device's self-check let through, where it ran.
  return checked_conv(d, d.cpu_kernels ? ConvKernel::Lanes : ConvKernel::Tiled);
}

void conv2d(Gpu& g, const Conv2D& a, const char* label) {
  const auto [h, w] = window(a.xs, a.ys, a.win, label);
  const int I = a.xs.c, O = a.ys.c;
  if (O <= 0) throw std::invalid_argument(std::string(label) + ": no output channels");
  need(a.x, a.xs.size() * 4, "input", label);
  need(a.y, a.ys.size() * 4, "output", label);
  need(a.w, (size_t(O) * a.win.kh * a.win.kw * I * 2 + 3) / 4 * 4, "fp16 filter", label);
  check_epilogue(a.ep, a.ys, label);
  const Epilogue& ep = a.ep;
  ConvPush push{uint32_t(a.xs.n), uint32_t(a.xs.h), uint32_t(a.xs.w), uint32_t(I),
                uint32_t(a.ys.h), uint32_t(a.ys.w), uint32_t(O), uint32_t(a.win.kh),
                uint32_t(a.win.kw), uint32_t(a.win.stride_h), uint32_t(a.win.stride_w),
                uint32_t(h.before), uint32_t(w.before)};
  const uint64_t M = uint64_t(a.ys.n) * a.ys.h * a.ys.w;
  const uint32_t flags[] = {ep.bias ? 1u : 0u, act_id(ep.act), ep.res ? 1u : 0u, act_id(ep.res_act),
                            ep.alpha ? 1u : 0u};
  const std::initializer_list<hvk::Binding> b = {
      hvk::in(a.x), hvk::in(a.w), hvk::in(ep.bias ? ep.bias : g.dummy),
      hvk::in(ep.alpha ? ep.alpha : g.dummy), hvk::in(ep.res ? ep.res : g.dummy), hvk::out(a.y)};

  // Lanes reads the input and the filter as texels (kernels/conv2d_lp.comp); where a view cannot
  // be made (offset, size) the tiled kernel runs instead.
  const bool v4 = I % 4 == 0;
  const bool texels = g.texels_fit(a.x, v4 ? 16 : 4) && g.texels_fit(a.w, v4 ? 8 : 2);
  // The tiled kernel's fixed 16×16 workgroup needs 256 invocations (the spec's minimum is 128):
  // below that, lanes where its texels fit, else the pipeline's limit check refuses, naming it.
  const bool tiled_fits = g.ctx.limits().maxComputeWorkGroupInvocations >= 256;
  if ((conv_family(g.ctx.info(), a.kernel) == ConvKernel::Tiled && tiled_fits) || !texels) {
    const hvk::Pipeline& p = g.pipeline("conv2d_tiled", 6, sizeof(push),
                                        {16u, 0u, 0u, flags[0], flags[1], flags[2], flags[3], flags[4]});
    const auto [gy, gz] = rows_yz(g, (M + 63) / 64);
    if (gz != 1) throw std::invalid_argument(std::string(label) + ": too many output pixels for one dispatch");
    g.rec.dispatch(p, b, &push, sizeof(push), uint32_t((O + 63) / 64), gy, 1, label);
    return;
  }
  // Lanes: 8 invocations (one SIMD vector of lavapipe's AVX2 lanes) and a TM × TN block of
  // sums each, as large as pays before spills (see kernels/matmul_lp.comp). From 128 output
  // channels the lanes run along O (TN channels 8 apart, TM = TN = 16); below, along pixels
  // (PIX: TN consecutive channels, TN near 16 and dividing O as evenly as it can, TM up to
  // 32 so the block keeps ~256 sums).
  const uint32_t lx = 8;
  const bool pix = O < 128;
  const uint32_t tn = pix ? (O + (O + 15) / 16 - 1) / ((O + 15) / 16) : 16;
  const uint32_t tm = pix ? std::min<uint32_t>(32, 256 / tn) : 16;
  const hvk::Pipeline& p = g.pipeline(v4 ? "conv2d_lp_v4" : "conv2d_lp", 6, sizeof(push),
                                      {lx, tm, tn, flags[0], flags[1], flags[2], flags[3], flags[4],
                                       pix ? 1u : 0u},
                                      0b11u);
  const std::initializer_list<hvk::Binding> bt = {
      hvk::in_texels(a.x, v4 ? VK_FORMAT_R32G32B32A32_SFLOAT : VK_FORMAT_R32_SFLOAT),
      hvk::in_texels(a.w, v4 ? VK_FORMAT_R16G16B16A16_SFLOAT : VK_FORMAT_R16_SFLOAT),
      hvk::in(ep.bias ? ep.bias : g.dummy), hvk::in(ep.alpha ? ep.alpha : g.dummy),
      hvk::in(ep.res ? ep.res : g.dummy), hvk::out(a.y)};
  if (pix) {
    const uint64_t gx = (M + uint64_t(lx) * tm - 1) / (uint64_t(lx) * tm);
    const auto [gy, gz] = rows_yz(g, (O + tn - 1) / tn);
    if (gx > g.ctx.limits().maxComputeWorkGroupCount[0])
      throw std::invalid_argument(std::string(label) + ": too many output pixels for one dispatch");
    g.rec.dispatch(p, bt, &push, sizeof(push), uint32_t(gx), gy, gz, label);
    return;
  }
  const auto [gy, gz] = rows_yz(g, (M + tm - 1) / tm);
  g.rec.dispatch(p, bt, &push, sizeof(push), uint32_t((O + lx * tn - 1) / (lx * tn)), gy, gz, label);
}

void depthwise_conv2d(Gpu& g, const Depthwise& a, const char* label) {
  const auto [h, w] = window(a.xs, a.ys, a.win, label);
  const int C = a.xs.c;
  if (a.ys.c != C)
    throw std::invalid_argument(std::string(label) + ": output channels " + std::to_string(a.ys.c) +
                                " differ from input channels " + std::to_string(C) + " (multiplier 1 only)");
  need(a.x, a.xs.size() * 4, "input", label);
  need(a.y, a.ys.size() * 4, "output", label);
  need(a.w, (size_t(C) * a.win.kh * a.win.kw * 2 + 3) / 4 * 4, "fp16 filter", label);
  check_epilogue(a.ep, a.ys, label);
  const Epilogue& ep = a.ep;
  const bool v4 = C % 4 == 0;
  const uint32_t cv = v4 ? C / 4 : C;
  // CPU devices: 8 lanes along channel groups, 8 pixel blocks per workgroup (fewer, larger
  // workgroups: lavapipe pays per workgroup too) and up to 16 pixels per invocation, split
  // evenly along the row (24 = 2 × 12, not 16 + 8), so each loaded input column serves up to
  // KW taps (measured on the palm graph: 4 pixels 1.5×, 8 pixels 1.1× the time of 16); GPUs: one pixel per invocation, 64 channel groups per workgroup.
  const bool cpu = conv_family(g.ctx.info(), a.kernel) == ConvKernel::Lanes;
  const uint32_t lx = cpu ? 8 : 64, ly = cpu ? 8 : 1;
  const uint32_t ow = uint32_t(a.ys.w);
  const uint32_t tp = cpu ? (ow + (ow + 15) / 16 - 1) / ((ow + 15) / 16) : 1;
  DwPush push{uint32_t(a.xs.n), uint32_t(a.xs.h), uint32_t(a.xs.w), cv, uint32_t(a.ys.h),
              uint32_t(a.ys.w), uint32_t(a.win.kh), uint32_t(a.win.stride_h), uint32_t(h.before),
              uint32_t(w.before)};
  const hvk::Pipeline& p =
      g.pipeline(v4 ? "depthwise_v4" : "depthwise", 6, sizeof(push),
                 {lx, tp, uint32_t(a.win.kw), uint32_t(a.win.stride_w), ep.bias ? 1u : 0u,
                  act_id(ep.act), ep.res ? 1u : 0u, act_id(ep.res_act), ep.alpha ? 1u : 0u, ly});
  const uint64_t blocks = uint64_t(a.ys.n) * a.ys.h * ((a.ys.w + tp - 1) / tp);
  const auto [gy, gz] = rows_yz(g, (blocks + ly - 1) / ly);
  g.rec.dispatch(p, {hvk::in(a.x), hvk::in(a.w), hvk::in(ep.bias ? ep.bias : g.dummy),
                     hvk::in(ep.alpha ? ep.alpha : g.dummy), hvk::in(ep.res ? ep.res : g.dummy),
                     hvk::out(a.y)},
                 &push, sizeof(push), (cv + lx - 1) / lx, gy, gz, label);
}

}  // namespace haptic::ops
