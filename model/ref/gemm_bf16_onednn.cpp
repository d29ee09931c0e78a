// The bf16 product on oneDNN's matmul. The weights are rounded to bf16 by our code (bf16.h),
// then reordered once into the layout oneDNN picks for a bf16 matmul of the layer's usual row
// count (format_tag::any): on AMX and AVX512-BF16 its brgemm kernels want blocked, VNNI-paired
// weights, and packing per call would cost as much as the product at the decoder's shapes.
// The activation is rounded per call into plain bf16 rows. A row count whose kernel does not
// take the packed layout (oneDNN chooses per shape) multiplies a plain copy instead: slower,
// same numbers.
#include "model/ref/bf16.h"
#include "model/ref/gemm_bf16.h"

#include <oneapi/dnnl/dnnl.hpp>

#include <vector>

namespace haptic::ref {

namespace {

const dnnl::engine& engine() {
  static const dnnl::engine e(dnnl::engine::kind::cpu, 0);
  return e;
}

using dims = dnnl::memory::dims;
using md = dnnl::memory::desc;
constexpr auto kBf16 = dnnl::memory::data_type::bf16;
constexpr auto kF32 = dnnl::memory::data_type::f32;

// Wᵀ (K,N) over plain bf16 rows of W (N,K): element (k, n) at n*K + k.
md plain_weights(int N, int K) { return md({K, N}, kBf16, dims{1, K}); }

dnnl::primitive_attr sum_attr(float beta) {
  dnnl::primitive_attr attr;
  if (beta != 0.f) {
    dnnl::post_ops po;
    po.append_sum(beta);
    attr.set_post_ops(po);
  }
  return attr;
}

}  // namespace

struct Bf16Weight::Packed {
  int N, K;
  md desc;            // the packed layout
  dnnl::memory mem;   // owns the packed weights
};

void Bf16Weight::PackedDelete::operator()(Packed* p) const { delete p; }

Bf16Weight::Packed* onednn_pack_bf16(const float* W, int N, int K, int m_hint) {
  std::vector<uint16_t> plain(size_t(N) * K);
  rows_to_bf16(W, K, plain.data(), K, N, K);
  const int M = m_hint > 0 ? m_hint : 1;
  const md src({M, K}, kBf16, dnnl::memory::format_tag::ab);
  const md any({K, N}, kBf16, dnnl::memory::format_tag::any);
  const md dst({M, N}, kF32, dnnl::memory::format_tag::ab);
  const dnnl::matmul::primitive_desc pd(dnnl::matmul::desc(src, any, dst), engine());
  auto* p = new Bf16Weight::Packed{N, K, pd.weights_desc(), dnnl::memory()};
  try {
    p->mem = dnnl::memory(p->desc, engine());
    dnnl::memory from(plain_weights(N, K), engine(), plain.data());
    dnnl::stream s(engine());
    dnnl::reorder(from, p->mem).execute(s, from, p->mem);
    s.wait();
  } catch (...) {
    delete p;
    throw;
  }
  return p;
}

bool onednn_bf16_supported() {
  static const bool ok = [] {
    try {
      const md src({8, 32}, kBf16, dnnl::memory::format_tag::ab), dst({8, 16}, kF32, dnnl::memory::format_tag::ab);
      dnnl::matmul::primitive_desc(dnnl::matmul::desc(src, plain_weights(16, 32), dst), engine());
      return true;
    } catch (const dnnl::error&) {
      return false;
    }
  }();
  return ok;
}

size_t onednn_packed_bytes(const Bf16Weight::Packed& p) { return p.desc.get_size(); }

void onednn_gemm_bf16(const Bf16Weight::Packed& p, const float* X, int ldx, float* Y, int ldy, int M,
                      float beta) {
  thread_local std::vector<uint16_t> xb;
  if (xb.size() < size_t(M) * p.K) xb.resize(size_t(M) * p.K);
  rows_to_bf16(X, ldx, xb.data(), p.K, M, p.K);
  const md src({M, p.K}, kBf16, dims{p.K, 1});
  const md dst({M, p.N}, kF32, dims{ldy, 1});
  const dnnl::primitive_attr attr = sum_attr(beta);
  thread_local dnnl::stream stream(engine());
  dnnl::memory ms(src, engine(), xb.data()), mdst(dst, engine(), Y);
  dnnl::matmul::primitive_desc pd;
  dnnl::memory mw;
  thread_local std::vector<uint16_t> unpacked;
  try {
    pd = dnnl::matmul::primitive_desc(dnnl::matmul::desc(src, p.desc, dst), attr, engine());
    mw = p.mem;
  } catch (const dnnl::error&) {
    // This row count's kernel wants another layout: unpack into plain rows for this call.
    unpacked.resize(size_t(p.N) * p.K);
    const md plain = plain_weights(p.N, p.K);
    mw = dnnl::memory(plain, engine(), unpacked.data());
    dnnl::reorder(p.mem, mw).execute(stream, const_cast<dnnl::memory&>(p.mem), mw);
    pd = dnnl::matmul::primitive_desc(dnnl::matmul::desc(src, plain, dst), attr, engine());
  }
  dnnl::matmul(pd).execute(stream, {{DNNL_ARG_SRC, ms}, {DNNL_ARG_WEIGHTS, mw}, {DNNL_ARG_DST, mdst}});
  stream.wait();
}

}  // namespace haptic::ref
