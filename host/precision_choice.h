#pragma once
// Which arithmetic the network's matrix products use (`--precision`, model/network.h's
// Precision), decided once for every command that loads a network (run, batch, demo, forward,
// the Python module), like the backend (backend_choice.h):
//   - f32 (the default), f16, bf16: taken as asked, if the backend implements it (f16: Vulkan's
//     fp16 weights; bf16: the CPU path's bf16 products); else one error naming what does;
//   - auto: bf16 on the CPU path where the CPU has its own bf16 units (AMX-BF16 or
//     AVX512-BF16, model/ref/cpu_isa.h) and the bf16 product measures faster than float32 on the
//     model's widest layer; f32 everywhere else (on Vulkan too: fp16 weights cost ~2 mm on the
//     joints, so they are only taken when asked for).
// The default stays f32 rather than auto: bf16 moves outputs by ~1e-3 of their range, and a run's
// numbers should not depend on which machine it landed on unless the user asked for that.
#include "model/config.h"
#include "model/ref/cpu_isa.h"

#include <CLI/CLI.hpp>

#include <functional>
#include <string>

namespace haptic {

struct PrecisionChoice {
  std::string precision;  // "f32", "f16" or "bf16"
  std::string why;        // one sentence for the user and summary.json
};

// --precision f32|f16|bf16|auto into `precision`, and --f16 as its alias (--precision f16; the
// two together are refused).
void add_precision_options(CLI::App& c, std::string& precision);

// Throws InputError when the resolved `backend` ("cpu" | "vulkan") does not implement the
// requested precision (auto always passes): checked before anything slow runs.
void check_precision_backend(const std::string& requested, const std::string& backend);

// The rule alone: `native` the CPU's bf16 units, `measure` gives the bf16 speedup (float32
// time / bf16 time), called only when auto needs it. Speedups up to kBf16MinSpeedup count
// as not faster.
inline constexpr double kBf16MinSpeedup = 1.1;  // under 10 % is within a shared machine's noise
PrecisionChoice choose_precision(const std::string& requested, const std::string& backend,
                                 ref::CpuBf16 native, const std::function<double()>& measure);

// choose_precision on this machine, measuring on `c`'s ViT MLP shape; `precision` is replaced
// by the chosen one and an auto choice printed on stderr ("haptic: precision f32 (auto: ...)")
// unless quiet.
PrecisionChoice resolve_precision(std::string& precision, const std::string& backend,
                                  const ModelConfig& c, bool quiet);

}  // namespace haptic
