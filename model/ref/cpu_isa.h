#pragma once
// Which instruction set the CPU path's hot kernels run on. The package is built for the
// architecture's baseline (x86-64: SSE2), so the kernels that carry the CPU path (model/ref/isa,
// model/detector/isa) are compiled once per level, each unit with its own flags, and one is
// picked at run time for the machine (OpenBLAS does the same for its own kernels).
// HAPTIC_CPU_ISA=avx512|avx2|baseline forces a level (the tests run the kernels on every level
// the CPU has; a level the CPU lacks is an error, never a crash).
#include <string>
#include <vector>

namespace haptic::ref {

enum class CpuIsa {
  Baseline,  // the architecture's baseline (x86-64: SSE2, 4-float packets)
  Avx2,      // x86-64-v3: AVX2 + FMA, 8-float packets
  Avx512,    // x86-64-v4: AVX-512 F/BW/CD/DQ/VL, 16-float packets
};

std::string isa_name(CpuIsa isa);  // "baseline", "avx2", "avx512"

// The levels compiled into this build (x86-64: all three; elsewhere baseline only).
std::vector<CpuIsa> built_isas();
// The best built level this CPU runs.
CpuIsa best_supported_isa();
bool cpu_supports(CpuIsa isa);

// The choice rule on its own: `forced` is HAPTIC_CPU_ISA's value (null when unset), `best` the
// best level the CPU runs. Throws InputError for an unknown name or a level above `best`.
CpuIsa choose_isa(const char* forced, CpuIsa best);

// The level in use, chosen once on first use (HAPTIC_CPU_ISA or the best supported).
CpuIsa cpu_isa();

// The CPU's own bf16 matrix units, which oneDNN's bf16 kernels use (the bf16 path runs on any
// CPU: without them it emulates the same arithmetic, model/ref/gemm_bf16.h). Read from CPUID at
// run time, with the OS saving the AVX-512 state (x86-64-v4) as a precondition; AMX's tile state
// is requested from Linux by oneDNN itself.
enum class CpuBf16 {
  None,
  Avx512Bf16,  // AVX512_BF16 dot products (Cooper Lake, Sapphire Rapids, AMD Zen 4/5)
  AmxBf16,     // AMX tiles with bf16 (Sapphire Rapids and later); such CPUs have AVX512_BF16 too
};
std::string bf16_unit_name(CpuBf16 u);  // "none", "avx512_bf16", "amx_bf16"
CpuBf16 cpu_native_bf16();

// The CPU's model name from /proc/cpuinfo ("AMD EPYC 7B13"), "unknown CPU" where it has none.
std::string cpu_model_name();

}  // namespace haptic::ref
