// The detector's depthwise convolution, compiled once per instruction-set level
// (detector_kernels.h).
#include "model/detector/cpu_pool.h"
#include "model/detector/isa/detector_kernels.h"
#include "model/detector/isa/epilogue_simd.h"

#include <algorithm>

namespace haptic::detector {

namespace {

using namespace simd;
constexpr int kPix = 4;  // output pixels per register block

struct Geometry {
  ref::Nhwc xs, ys;
  ref::Window win;
  int pad_y = 0, pad_x = 0;
};

// kPix output pixels starting at ox, all of whose taps lie inside the row (ix in [0, W)).
inline void interior_block(const float* x, const float* w, const Geometry& g, int n, int oy,
                           int ky0, int ky1, int ox, float* y, const Epilogue& e,
                           const float* res) {
  const int C = g.xs.c, kw = g.win.kw, sw = g.win.stride_w;
  const int ix0 = ox * sw - g.pad_x;
  int c = 0;
  for (; c + L <= C; c += L) {
    P acc[kPix];
    const P b = e.bias ? ei::ploadu<P>(e.bias + c) : ei::pset1<P>(0.f);
    for (int j = 0; j < kPix; ++j) acc[j] = b;
    for (int ky = ky0; ky < ky1; ++ky) {
      const int iy = oy * g.win.stride_h - g.pad_y + ky;
      const float* xr = x + ((size_t(n) * g.xs.h + iy) * g.xs.w + ix0) * C + c;
      const float* wr = w + size_t(ky) * kw * C + c;
      for (int kx = 0; kx < kw; ++kx) {
        const P wv = ei::ploadu<P>(wr + size_t(kx) * C);
        for (int j = 0; j < kPix; ++j)
          acc[j] = ei::pmadd(ei::ploadu<P>(xr + size_t(j * sw + kx) * C), wv, acc[j]);
      }
    }
    Epilogue rest = e;
    rest.bias = nullptr;
    for (int j = 0; j < kPix; ++j)
      ei::pstoreu(y + size_t(j) * C + c,
                  epi_p(acc[j], rest, res ? res + size_t(j) * C : nullptr, c));
  }
  for (; c < C; ++c)  // channel tail
    for (int j = 0; j < kPix; ++j) {
      float s = e.bias ? e.bias[c] : 0.f;
      for (int ky = ky0; ky < ky1; ++ky) {
        const int iy = oy * g.win.stride_h - g.pad_y + ky;
        const float* xr = x + ((size_t(n) * g.xs.h + iy) * g.xs.w + ix0 + j * sw) * C + c;
        for (int kx = 0; kx < kw; ++kx) s += xr[size_t(kx) * C] * w[(size_t(ky) * kw + kx) * C + c];
      }
      Epilogue rest = e;
      rest.bias = nullptr;
      y[size_t(j) * C + c] = epi_s(s, rest, res ? res + size_t(j) * C : nullptr, c);
    }
}

// The same for a stride S and KW known at compile time: the S·(kPix − 1) + KW input packets of
// a filter row are loaded once and each feeds up to KW FMAs (the generic block reloads them
// per tap, which makes it load-bound).
template <int KW, int S>
inline void interior_block_fixed(const float* x, const float* w, const Geometry& g, int n, int oy,
                              int ky0, int ky1, int ox, float* y, const Epilogue& e,
                              const float* res) {
  const int C = g.xs.c;
  const int ix0 = ox * S - g.pad_x;
  constexpr int kSpan = S * (kPix - 1) + KW;
  Epilogue rest = e;
  rest.bias = nullptr;
  for (int c = 0; c + L <= C; c += L) {
    P acc[kPix];
    const P b = e.bias ? ei::ploadu<P>(e.bias + c) : ei::pset1<P>(0.f);
    for (int j = 0; j < kPix; ++j) acc[j] = b;
    for (int ky = ky0; ky < ky1; ++ky) {
      const int iy = oy * g.win.stride_h - g.pad_y + ky;
      const float* xr = x + ((size_t(n) * g.xs.h + iy) * g.xs.w + ix0) * C + c;
      const float* wr = w + size_t(ky) * KW * C + c;
      P xv[kSpan];
      for (int m = 0; m < kSpan; ++m) xv[m] = ei::ploadu<P>(xr + size_t(m) * C);
      for (int kx = 0; kx < KW; ++kx) {
        const P wv = ei::ploadu<P>(wr + size_t(kx) * C);
        for (int j = 0; j < kPix; ++j) acc[j] = ei::pmadd(xv[S * j + kx], wv, acc[j]);
      }
    }
    for (int j = 0; j < kPix; ++j)
      ei::pstoreu(y + size_t(j) * C + c,
                  epi_p(acc[j], rest, res ? res + size_t(j) * C : nullptr, c));
  }
}

// One output pixel with any of its taps possibly outside the input.
inline void edge_pixel(const float* x, const float* w, const Geometry& g, int n, int oy, int ky0,
                       int ky1, int ox, float* y, const Epilogue& e, const float* res) {
  const int C = g.xs.c, kw = g.win.kw;
  const int ix0 = ox * g.win.stride_w - g.pad_x;
  const int kx0 = std::max(0, -ix0), kx1 = std::min(kw, g.xs.w - ix0);
  Epilogue rest = e;
  rest.bias = nullptr;
  int c = 0;
  for (; c + L <= C; c += L) {
    P acc = e.bias ? ei::ploadu<P>(e.bias + c) : ei::pset1<P>(0.f);
    for (int ky = ky0; ky < ky1; ++ky) {
      const int iy = oy * g.win.stride_h - g.pad_y + ky;
      const float* xr = x + ((size_t(n) * g.xs.h + iy) * g.xs.w + ix0) * C + c;
      const float* wr = w + size_t(ky) * kw * C + c;
      for (int kx = kx0; kx < kx1; ++kx)
        acc = ei::pmadd(ei::ploadu<P>(xr + size_t(kx) * C), ei::ploadu<P>(wr + size_t(kx) * C), acc);
    }
    ei::pstoreu(y + c, epi_p(acc, rest, res, c));
  }
  for (; c < C; ++c) {
    float s = e.bias ? e.bias[c] : 0.f;
    for (int ky = ky0; ky < ky1; ++ky) {
      const int iy = oy * g.win.stride_h - g.pad_y + ky;
      const float* xr = x + ((size_t(n) * g.xs.h + iy) * g.xs.w + ix0) * C + c;
      for (int kx = kx0; kx < kx1; ++kx) s += xr[size_t(kx) * C] * w[(size_t(ky) * kw + kx) * C + c];
    }
    y[c] = epi_s(s, rest, res, c);
  }
}

}  // namespace

void isa::depthwise_conv(const float* x, ref::Nhwc xs, const float* w, ref::Nhwc ys,
                    const ref::Window& win, float* y, const Epilogue& e) {
  Geometry g{xs, ys, win};
  g.pad_y = ref::tflite_axis(xs.h, win.kh, win.stride_h, win.padding).before;
  g.pad_x = ref::tflite_axis(xs.w, win.kw, win.stride_w, win.padding).before;
  const int C = xs.c;
  // Output columns whose taps all lie inside: ix0 = ox·s − pad ≥ 0 and ix0 + kw − 1 < W.
  const int ox_lo = std::min(ys.w, (g.pad_x + win.stride_w - 1) / win.stride_w);
  int ox_hi = ox_lo;  // one past the last interior column
  while (ox_hi < ys.w && ox_hi * win.stride_w - g.pad_x + win.kw <= xs.w) ++ox_hi;
  const long rows = long(ys.n) * ys.h;
  // The register-reuse kernels: KW 3 or 5, stride 1 or 2, channels a multiple of the packet.
  const bool fixable = C % L == 0 && (win.kw == 3 || win.kw == 5) && win.stride_w <= 2;
  const int fixed = fixable ? win.kw * 10 + win.stride_w : 0;
  const bool threads = double(ys.size()) * win.kh * win.kw > 1e5;
  parallel_for(rows, [&](long r) {
    const int n = int(r / ys.h), oy = int(r % ys.h);
    const int iy0 = oy * win.stride_h - g.pad_y;
    const int ky0 = std::max(0, -iy0), ky1 = std::min(win.kh, xs.h - iy0);
    float* yrow = y + size_t(r) * ys.w * C;
    const float* rrow = e.residual ? e.residual + size_t(r) * ys.w * C : nullptr;
    auto res_at = [&](int ox) { return rrow ? rrow + size_t(ox) * C : nullptr; };
    int ox = 0;
    for (; ox < ox_lo; ++ox) edge_pixel(x, w, g, n, oy, ky0, ky1, ox, yrow + size_t(ox) * C, e, res_at(ox));
    for (; ox + kPix <= ox_hi; ox += kPix) {
      float* yp = yrow + size_t(ox) * C;
      switch (fixed) {
        case 31: interior_block_fixed<3, 1>(x, w, g, n, oy, ky0, ky1, ox, yp, e, res_at(ox)); break;
        case 51: interior_block_fixed<5, 1>(x, w, g, n, oy, ky0, ky1, ox, yp, e, res_at(ox)); break;
        case 32: interior_block_fixed<3, 2>(x, w, g, n, oy, ky0, ky1, ox, yp, e, res_at(ox)); break;
        case 52: interior_block_fixed<5, 2>(x, w, g, n, oy, ky0, ky1, ox, yp, e, res_at(ox)); break;
        default: interior_block(x, w, g, n, oy, ky0, ky1, ox, yp, e, res_at(ox));
      }
    }
    for (; ox < ys.w; ++ox) edge_pixel(x, w, g, n, oy, ky0, ky1, ox, yrow + size_t(ox) * C, e, res_at(ox));
  }, threads);
}

}  // namespace haptic::detector
