// oneDNN's matmul primitive. Its primitive cache keeps the compiled kernel per shape, so the
// descriptor built on every call costs a lookup; the weights stay in the caller's layout (on
// AVX2 oneDNN 2.6 implements f32 matmul as its jit GEMM, which takes them as they are).
#include "model/ref/gemm_backends.h"

#include <oneapi/dnnl/dnnl.hpp>

namespace haptic::ref {

namespace {

const dnnl::engine& engine() {
  static const dnnl::engine e(dnnl::engine::kind::cpu, 0);
  return e;
}

}  // namespace

std::string onednn_version() {
  const dnnl_version_t* v = dnnl_version();
  return "oneDNN " + std::to_string(v->major) + "." + std::to_string(v->minor) + "." +
         std::to_string(v->patch);
}

void gemm_nt_onednn(const float* X, int ldx, const float* W, int ldw, float* Y, int ldy, int M,
                    int N, int K, float beta) {
  using dims = dnnl::memory::dims;
  using md = dnnl::memory::desc;
  const auto f32 = dnnl::memory::data_type::f32;
  const md src({M, K}, f32, dims{ldx, 1});
  const md wei({K, N}, f32, dims{1, ldw});  // Wᵀ: element (k, n) at n * ldw + k
  const md dst({M, N}, f32, dims{ldy, 1});
  dnnl::primitive_attr attr;
  if (beta != 0.f) {
    dnnl::post_ops po;
    po.append_sum(beta);
    attr.set_post_ops(po);
  }
  const dnnl::matmul::primitive_desc pd(dnnl::matmul::desc(src, wei, dst), attr, engine());
  thread_local dnnl::stream stream(engine());
  dnnl::memory ms(src, engine(), const_cast<float*>(X)), mw(wei, engine(), const_cast<float*>(W)),
      mdst(dst, engine(), Y);
  dnnl::matmul(pd).execute(stream, {{DNNL_ARG_SRC, ms}, {DNNL_ARG_WEIGHTS, mw}, {DNNL_ARG_DST, mdst}});
  stream.wait();
}

}  // namespace haptic::ref
