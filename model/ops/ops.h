#pragma once
// Recording of the kernels in kernels/ onto a hvk::Recorder. Each op checks its arguments,
// picks its pipeline (specialised by shape class and flags) and records one or two dispatches;
// nothing runs until the recorder submits. CPU twins: model/ref/ops_ref.h.
#include "engine/memory.h"
#include "engine/pipeline.h"
#include "engine/recorder.h"
#include "model/ref/ops_ref.h"

#include <cstdint>
#include <string>

namespace haptic::ops {

using hvk::Slice;

// What every op records onto: the device, its pipeline cache and the recorder in use.
class Gpu {
 public:
  Gpu(hvk::Context& ctx, hvk::PipelineCache& pipes, hvk::Recorder& rec, hvk::Arena& scratch);
  hvk::Context& ctx;
  hvk::PipelineCache& pipes;
  hvk::Recorder& rec;
  // Bound where an optional input is absent (the shader's flag keeps it unread).
  Slice dummy;
  // Whether a slice can be bound as texels of `texel_bytes` (hvk::in_texels): its offset on the
  // device's texel alignment and its size within the device's texel count.
  bool texels_fit(const Slice& s, uint32_t texel_bytes) const;
  // texel_mask: the bindings the shader reads as texel buffers (hvk::Pipeline).
  const hvk::Pipeline& pipeline(const char* shader, uint32_t bindings, uint32_t push_bytes,
                                std::initializer_list<uint32_t> spec, uint32_t texel_mask = 0);
  // The largest power of two up to `preferred` that the device's workgroup limits
  // (maxComputeWorkGroupInvocations, maxComputeWorkGroupSize[0]) allow: the local size of the
  // 1-D kernels whose results do not depend on it (256 everywhere the spec's 128 is not the limit).
  uint32_t local_1d(uint32_t preferred) const;
  // Workgroup counts for `n` invocations of `local` each, spread over x and y past the
  // 65535 limit of x.
  void dispatch_1d(const hvk::Pipeline& p, std::initializer_list<hvk::Binding> b, const void* push,
                   uint32_t push_bytes, uint64_t n, uint32_t local, const char* label);
};

// Which matmul kernel records a Linear. Auto picks per device and shape (model/ops/matmul.cpp);
// the others force one, so tests can run every kernel on whatever device they have. A forced
// kernel that cannot handle the call (alignment, subgroup size) falls back to Generic; Coop
// (matrix units, fp16 weights) falls back to Tiled where the device cannot run it.
enum class MatmulKernel { Auto, Generic, Lanes, Tiled, Coop };

// The family a request resolves to on a device, before the per-call alignment fallbacks:
// Auto is Coop for fp16 weights where DeviceInfo::coop_matmul_f16, Lanes on CPU devices, else
// Tiled.
MatmulKernel matmul_family(const hvk::DeviceInfo& d, MatmulKernel requested, bool w_f16);

struct Linear {
  Slice x; uint32_t x_off = 0, ldx = 0;  // ldx 0: K
  Slice w; bool w_f16 = false;           // (N, K); f16: halves packed two per uint
  Slice b;                               // (N) or empty
  Slice r; uint32_t r_off = 0;           // residual (M, N) with stride ldy, or empty
  Slice y; uint32_t y_off = 0, ldy = 0;  // ldy 0: N
  int M = 0, N = 0, K = 0;
  ref::Act act = ref::Act::None;
  MatmulKernel kernel = MatmulKernel::Auto;
};
void linear(Gpu& g, const Linear& a, const char* label = "linear");

void layernorm(Gpu& g, const Slice& x, const Slice& gamma, const Slice& beta, const Slice& y,
               int rows, int cols, float eps, uint32_t x_off = 0, uint32_t y_off = 0,
               uint32_t ldx = 0, uint32_t ldy = 0, const char* label = "layernorm");

struct Attention {
  Slice q; uint32_t q_off = 0, ldq = 0;
  Slice k; uint32_t k_off = 0, ldk = 0;
  Slice v; uint32_t v_off = 0, ldv = 0;
  Slice o; uint32_t o_off = 0, ldo = 0;
  int batch = 1, heads = 1, Lq = 1, Lk = 1, dh = 1;
  float scale = 1.f;
};
void attention(Gpu& g, const Attention& a, const char* label = "attention");

// x += y (n elements)
void add(Gpu& g, const Slice& x, const Slice& y, uint64_t n, const char* label = "add");
// X (rows, cols) += v (cols) on every row
void add_row(Gpu& g, const Slice& x, const Slice& v, int rows, int cols, const char* label = "add_row");
// out = X + v broadcast by row (X unchanged)
void add_row_to(Gpu& g, const Slice& x, const Slice& v, const Slice& out, int rows, int cols,
                const char* label = "add_row_to");
void scale(Gpu& g, const Slice& x, float alpha, uint64_t n, const char* label = "scale");

// The ViT patch embedding: im2col of the column-sliced, zero-padded images into `cols`
// (N·gh·gw, 3·p·p) and one matmul with the (C, 3, p, p) weight into out (N·gh·gw, C).
struct PatchEmbed {
  Slice img;  // (N, 3, H, Wfull)
  Slice cols; // scratch, N*gh*gw*3*p*p floats
  Slice w; bool w_f16 = false;
  Slice b;
  Slice out;
  int N = 0, H = 0, Wfull = 0, col0 = 0, Wc = 0, pad = 0, patch = 16, C = 0;
  int gh() const { return (H + 2 * pad - patch) / patch + 1; }
  int gw() const { return (Wc + 2 * pad - patch) / patch + 1; }
};
void patch_embed(Gpu& g, const PatchEmbed& a);

// n sets of six numbers -> n row-major 3x3. Set i is joint i % per_row of row i / per_row
// (row stride lda elements).
void rot6d(Gpu& g, const Slice& a, const Slice& R, uint32_t n, uint32_t per_row, uint32_t lda,
           uint32_t a_off = 0);

}  // namespace haptic::ops
