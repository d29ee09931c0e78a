#pragma once
// The fused epilogue on Eigen packets and on scalars, shared by the detector CPU kernels
// (isa/gemm_kernels.cpp, isa/depthwise_kernels.cpp), on the packets of the level
// they are compiled for: y = prelu(post(act(y + bias) + residual)).
#include "model/detector/gemm_epilogue.h"

#include <Eigen/Core>

#include <algorithm>

namespace haptic::detector::simd {

namespace ei = Eigen::internal;
using P = ei::packet_traits<float>::type;
constexpr int L = ei::packet_traits<float>::size;  // floats per packet

using tflite::Activation;

inline float act_s(float v, Activation a) {
  if (a == Activation::Relu) return std::max(v, 0.f);
  if (a == Activation::Relu6) return std::min(std::max(v, 0.f), 6.f);
  return v;
}

inline P act_p(P v, Activation a) {
  if (a == Activation::None) return v;
  v = ei::pmax(v, ei::pzero(v));
  if (a == Activation::Relu6) v = ei::pmin(v, ei::pset1<P>(6.f));
  return v;
}

// The epilogue on the packet at columns [c, c + L) of a row whose residual row is res_row.
inline P epi_p(P v, const Epilogue& e, const float* res_row, int c) {
  if (e.bias) v = ei::padd(v, ei::ploadu<P>(e.bias + c));
  v = act_p(v, e.act);
  if (res_row) v = ei::padd(v, ei::ploadu<P>(res_row + c));
  v = act_p(v, e.post);
  if (e.alpha) {
    const P neg = ei::pmul(v, ei::ploadu<P>(e.alpha + c));
    v = ei::pselect(ei::pcmp_lt(v, ei::pzero(v)), neg, v);
  }
  return v;
}

inline float epi_s(float v, const Epilogue& e, const float* res_row, int c) {
  if (e.bias) v += e.bias[c];
  v = act_s(v, e.act);
  if (res_row) v += res_row[c];
  v = act_s(v, e.post);
  if (e.alpha && v < 0.f) v *= e.alpha[c];
  return v;
}

}  // namespace haptic::detector::simd
