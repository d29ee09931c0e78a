#pragma once
// How much faster the bf16 product (gemm_bf16.h) runs than the float32 one on this machine,
// for `--precision auto`: bf16 is only worth its rounding where it is faster.
namespace haptic::ref {

// float32 time / bf16 time of Y (M,N) = X (M,K)·Wᵀ on random data, the best of `reps` timings
// each after a warm-up (the first call builds oneDNN's kernel and packs nothing: the weight is
// packed before timing, as at load).
double measure_bf16_speedup(int M, int N, int K, int reps = 3);

}  // namespace haptic::ref
