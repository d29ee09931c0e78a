// The plain versions of the detector operators: direct loops that follow TFLite's reference
// kernels term by term, so they are easy to check and serve as the twins of every fast path
// (model/detector/graph_cpu.cpp) and of the Vulkan kernels.
#include "model/ref/conv_ref.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

namespace haptic::ref {

namespace {

// Shape mistakes here are the caller's bug (the graph plan checks the file's shapes first).
[[noreturn]] void bad_shape(const char* op, const std::string& what) {
  throw std::invalid_argument(std::string(op) + ": " + what);
}

std::string str(Nhwc s) {
  return "(" + std::to_string(s.n) + "," + std::to_string(s.h) + "," + std::to_string(s.w) + "," +
         std::to_string(s.c) + ")";
}

inline float activate(float v, tflite::Activation act) {
  switch (act) {
    case tflite::Activation::None: return v;
    case tflite::Activation::Relu: return std::max(v, 0.f);
    case tflite::Activation::Relu6: return std::min(std::max(v, 0.f), 6.f);
  }
  return v;
}

struct Geometry {
  AxisPad y, x;
};

// The window's output extent and leading padding on both axes, checked against ys.
Geometry window_geometry(const char* op, Nhwc xs, Nhwc ys, const Window& win, bool same_c) {
  if (win.kh < 1 || win.kw < 1 || win.stride_h < 1 || win.stride_w < 1)
    bad_shape(op, "window and strides must be positive");
  Geometry g{tflite_axis(xs.h, win.kh, win.stride_h, win.padding),
             tflite_axis(xs.w, win.kw, win.stride_w, win.padding)};
  if (ys.n != xs.n || ys.h != g.y.out || ys.w != g.x.out || (same_c && ys.c != xs.c))
    bad_shape(op, "input " + str(xs) + " gives output (" + std::to_string(xs.n) + "," +
                      std::to_string(g.y.out) + "," + std::to_string(g.x.out) + ",·), not " +
                      str(ys));
  return g;
}

inline size_t at(Nhwc s, int n, int y, int x, int c) {
  return ((size_t(n) * s.h + y) * s.w + x) * s.c + c;
}

}  // namespace

AxisPad tflite_axis(int in, int k, int stride, tflite::Padding p) {
  AxisPad a;
  if (p == tflite::Padding::Same) {
    a.out = (in + stride - 1) / stride;
    const int total = std::max((a.out - 1) * stride + k - in, 0);
    a.before = total / 2;  // the odd one goes after (bottom/right)
  } else {
    a.out = in >= k ? (in - k) / stride + 1 : 0;
    a.before = 0;
  }
  return a;
}

void conv2d(const float* x, Nhwc xs, const float* w, const float* bias, float* y, Nhwc ys,
            const Window& win) {
  const Geometry g = window_geometry("conv2d", xs, ys, win, false);
  const int I = xs.c, O = ys.c;
  for (int n = 0; n < ys.n; ++n)
    for (int oy = 0; oy < ys.h; ++oy)
      for (int ox = 0; ox < ys.w; ++ox)
        for (int o = 0; o < O; ++o) {
          float s = bias ? bias[o] : 0.f;
          for (int ky = 0; ky < win.kh; ++ky) {
            const int iy = oy * win.stride_h - g.y.before + ky;
            if (iy < 0 || iy >= xs.h) continue;
            for (int kx = 0; kx < win.kw; ++kx) {
              const int ix = ox * win.stride_w - g.x.before + kx;
              if (ix < 0 || ix >= xs.w) continue;
              const float* xp = x + at(xs, n, iy, ix, 0);
              const float* wp = w + ((size_t(o) * win.kh + ky) * win.kw + kx) * I;
              for (int i = 0; i < I; ++i) s += xp[i] * wp[i];
            }
          }
          y[at(ys, n, oy, ox, o)] = activate(s, win.act);
        }
}

void depthwise_conv2d(const float* x, Nhwc xs, const float* w, const float* bias, float* y,
                      Nhwc ys, const Window& win) {
  const Geometry g = window_geometry("depthwise_conv2d", xs, ys, win, true);
  const int C = xs.c;
  for (int n = 0; n < ys.n; ++n)
    for (int oy = 0; oy < ys.h; ++oy)
      for (int ox = 0; ox < ys.w; ++ox)
        for (int c = 0; c < C; ++c) {
          float s = bias ? bias[c] : 0.f;
          for (int ky = 0; ky < win.kh; ++ky) {
            const int iy = oy * win.stride_h - g.y.before + ky;
            if (iy < 0 || iy >= xs.h) continue;
            for (int kx = 0; kx < win.kw; ++kx) {
              const int ix = ox * win.stride_w - g.x.before + kx;
              if (ix < 0 || ix >= xs.w) continue;
              s += x[at(xs, n, iy, ix, c)] * w[(size_t(ky) * win.kw + kx) * C + c];
            }
          }
          y[at(ys, n, oy, ox, c)] = activate(s, win.act);
        }
}

void prelu(const float* x, const float* alpha, float* y, size_t pixels, int c) {
  for (size_t p = 0; p < pixels; ++p)
    for (int k = 0; k < c; ++k) {
      const float v = x[p * c + k];
      y[p * c + k] = v >= 0.f ? v : alpha[k] * v;
    }
}

void add(const float* a, const float* b, float* y, size_t n, tflite::Activation act) {
  for (size_t i = 0; i < n; ++i) y[i] = activate(a[i] + b[i], act);
}

void max_pool2d(const float* x, Nhwc xs, float* y, Nhwc ys, const Window& win) {
  const Geometry g = window_geometry("max_pool2d", xs, ys, win, true);
  for (int n = 0; n < ys.n; ++n)
    for (int oy = 0; oy < ys.h; ++oy)
      for (int ox = 0; ox < ys.w; ++ox)
        for (int c = 0; c < xs.c; ++c) {
          float m = std::numeric_limits<float>::lowest();
          for (int ky = 0; ky < win.kh; ++ky) {
            const int iy = oy * win.stride_h - g.y.before + ky;
            if (iy < 0 || iy >= xs.h) continue;
            for (int kx = 0; kx < win.kw; ++kx) {
              const int ix = ox * win.stride_w - g.x.before + kx;
              if (ix < 0 || ix >= xs.w) continue;
              m = std::max(m, x[at(xs, n, iy, ix, c)]);
            }
          }
          y[at(ys, n, oy, ox, c)] = activate(m, win.act);
        }
}

void pad(const float* x, Nhwc xs, float* y, Nhwc ys, const int pads[4][2]) {
  const int in[4] = {xs.n, xs.h, xs.w, xs.c}, out[4] = {ys.n, ys.h, ys.w, ys.c};
  for (int d = 0; d < 4; ++d)
    if (pads[d][0] < 0 || pads[d][1] < 0 || in[d] + pads[d][0] + pads[d][1] != out[d])
      bad_shape("pad", "input " + str(xs) + " padded by dimension " + std::to_string(d) +
                           " does not give " + str(ys));
  std::fill(y, y + ys.size(), 0.f);
  for (int n = 0; n < xs.n; ++n)
    for (int h = 0; h < xs.h; ++h)
      for (int w = 0; w < xs.w; ++w)
        for (int c = 0; c < xs.c; ++c)
          y[at(ys, n + pads[0][0], h + pads[1][0], w + pads[2][0], c + pads[3][0])] =
              x[at(xs, n, h, w, c)];
}

namespace {

// Where output index v samples the input axis, as TFLite's reference RESIZE_BILINEAR computes
// it in float32: the source coordinate, and the two neighbours clamped into the input.
struct Sample {
  float pos = 0;
  int lo = 0, hi = 0;
};

Sample sample(int v, float scale, bool half_pixel, int in) {
  Sample s;
  s.pos = half_pixel ? (float(v) + 0.5f) * scale - 0.5f : float(v) * scale;
  s.lo = std::max(int(std::floor(s.pos)), 0);
  s.hi = std::min(int(std::ceil(s.pos)), in - 1);
  return s;
}

float axis_scale(int in, int out, bool align_corners) {
  if (align_corners && out > 1) return float(in - 1) / float(out - 1);
  return float(in) / float(out);
}

}  // namespace

void resize_bilinear(const float* x, Nhwc xs, float* y, Nhwc ys, bool align_corners,
                     bool half_pixel_centers) {
  if (ys.n != xs.n || ys.c != xs.c || ys.h < 1 || ys.w < 1)
    bad_shape("resize_bilinear", "input " + str(xs) + " cannot give " + str(ys));
  if (align_corners && half_pixel_centers)
    bad_shape("resize_bilinear", "align_corners and half_pixel_centers together");
  const float sy = axis_scale(xs.h, ys.h, align_corners);
  const float sx = axis_scale(xs.w, ys.w, align_corners);
  for (int n = 0; n < ys.n; ++n)
    for (int oy = 0; oy < ys.h; ++oy) {
      const Sample a = sample(oy, sy, half_pixel_centers, xs.h);
      // The weights are taken from lo even when pos < lo (pos < 0 clamps lo to 0): then
      // lo == hi and the two weights still sum to 1, as in TFLite.
      const float fy = a.pos - float(a.lo);
      for (int ox = 0; ox < ys.w; ++ox) {
        const Sample b = sample(ox, sx, half_pixel_centers, xs.w);
        const float fx = b.pos - float(b.lo);
        for (int c = 0; c < xs.c; ++c)
          y[at(ys, n, oy, ox, c)] = x[at(xs, n, a.lo, b.lo, c)] * (1 - fy) * (1 - fx) +
                                    x[at(xs, n, a.hi, b.lo, c)] * fy * (1 - fx) +
                                    x[at(xs, n, a.lo, b.hi, c)] * (1 - fy) * fx +
                                    x[at(xs, n, a.hi, b.hi, c)] * fy * fx;
      }
    }
}

void mean_hw(const float* x, Nhwc xs, float* y) {
  const size_t count = size_t(xs.h) * xs.w;
  for (int n = 0; n < xs.n; ++n)
    for (int c = 0; c < xs.c; ++c) {
      float s = 0.f;
      for (size_t p = 0; p < count; ++p) s += x[(size_t(n) * count + p) * xs.c + c];
      y[size_t(n) * xs.c + c] = s / float(count);
    }
}

void fully_connected(const float* x, int rows, int in, const float* w, const float* bias,
                     float* y, int out, tflite::Activation act) {
  for (int r = 0; r < rows; ++r)
    for (int o = 0; o < out; ++o) {
      float s = bias ? bias[o] : 0.f;
      for (int i = 0; i < in; ++i) s += x[size_t(r) * in + i] * w[size_t(o) * in + i];
      y[size_t(r) * out + o] = activate(s, act);
    }
}

void logistic(const float* x, float* y, size_t n) {
  for (size_t i = 0; i < n; ++i) y[i] = 1.f / (1.f + std::exp(-x[i]));
}

void concat(const float* const* xs, const size_t* inner, int count, size_t outer, float* y) {
  size_t total = 0;
  for (int i = 0; i < count; ++i) total += inner[i];
  for (size_t o = 0; o < outer; ++o) {
    float* dst = y + o * total;
    for (int i = 0; i < count; ++i) {
      std::copy(xs[i] + o * inner[i], xs[i] + (o + 1) * inner[i], dst);
      dst += inner[i];
    }
  }
}

}  // namespace haptic::ref
