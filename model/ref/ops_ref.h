#pragma once
// CPU reference of every GPU kernel (Eigen, float32 arithmetic, double where it costs nothing).
// The GPU tests compare against these; the CPU backend is built from them.
// All matrices are row-major. Leading dimensions (ld*) count elements between rows.
#include <cstdint>

namespace haptic::ref {

enum class Act { None, Gelu };  // Gelu: exact erf form, 0.5 x (1 + erf(x / sqrt 2))

// Y = act(X·Wᵀ + b) + R. X (M,K), W (N,K) as PyTorch stores Linear weights, b (N) or null,
// R (M,N) or null (residual added after the activation). Y may alias R.
void linear(const float* X, const float* W, const float* b, float* Y, int M, int N, int K,
            Act act = Act::None, const float* R = nullptr);

// The same around another product: gemm(ctx, X, Y, beta) computes Y (M,N) = X·Wᵀ + beta·Y with
// leading dimensions K and N (the bf16 path's, model/ref/linear_layer.h).
using GemmCall = void (*)(const void* ctx, const float* X, float* Y, int M, int N, int K, float beta);
void linear_with(GemmCall gemm, const void* ctx, const float* X, const float* b, float* Y, int M,
                 int N, int K, Act act = Act::None, const float* R = nullptr);

// The same with W stored as IEEE half (uint16 bits); accumulation in float32.
void linear_f16w(const float* X, const uint16_t* W, const float* b, float* Y, int M, int N, int K,
                 Act act = Act::None, const float* R = nullptr);

// LayerNorm over the last axis: biased variance, affine.
void layernorm(const float* X, const float* gamma, const float* beta, float* Y, int rows, int cols,
               float eps);

// Multi-head attention softmax(Q·Kᵀ·scale)·V over `batch` independent sequences.
// Row i of sequence s: Q + (s*Lq + i)*ldq, K + (s*Lk + j)*ldk, V + (s*Lk + j)*ldv,
// O + (s*Lq + i)*ldo. Head h uses columns h*dh .. h*dh+dh-1 of each.
void attention(const float* Q, int ldq, const float* K, int ldk, const float* V, int ldv, float* O,
               int ldo, int batch, int heads, int Lq, int Lk, int dh, float scale);

// x[i] += y[i]
void add(float* x, const float* y, int64_t n);
// X (rows, cols) += v (cols) on every row
void add_row(float* X, const float* v, int rows, int cols);
void gelu(float* x, int64_t n);

// Patch embedding with the ViT's column slice and zero padding.
// img: (N, 3, H, Wfull) normalised; the network sees columns col0 .. col0+Wc-1, padded by `pad`
// zeros on all four sides; conv weight Wt (C, 3, p, p), bias (C). Out: (N, gh*gw, C), token
// index r*gw + c, patch (r,c) covering padded rows r*p .. r*p+p-1.
void patch_embed(const float* img, int N, int H, int Wfull, int col0, int Wc, int pad, int p,
                 const float* Wt, const float* bias, int C, float* out);

// 6D -> rotation (SPEC §1): n sets of six numbers to n row-major 3x3 matrices whose columns
// are b1, b2, b3.
void rot6d_to_matrix(const float* a, float* R, int64_t n);

}  // namespace haptic::ref
