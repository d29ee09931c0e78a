#include "model/ref/cpu_isa.h"

#include "model/io/array.h"

#if HAPTIC_ISA_X86
#include <cpuid.h>
#endif

#include <cctype>
#include <cstdlib>
#include <fstream>

namespace haptic::ref {

std::string isa_name(CpuIsa isa) {
  switch (isa) {
    case CpuIsa::Avx512: return "avx512";
    case CpuIsa::Avx2: return "avx2";
    case CpuIsa::Baseline: break;
  }
  return "baseline";
}

std::vector<CpuIsa> built_isas() {
#if HAPTIC_ISA_X86
  return {CpuIsa::Baseline, CpuIsa::Avx2, CpuIsa::Avx512};
#else
  return {CpuIsa::Baseline};
#endif
}

bool cpu_supports(CpuIsa isa) {
  if (isa == CpuIsa::Baseline) return true;
#if HAPTIC_ISA_X86
  __builtin_cpu_init();
  // The units are built with -march=x86-64-v3 / -v4; GCC's check covers the same feature sets
  // (and the OS saving the wider registers).
  if (isa == CpuIsa::Avx2) return __builtin_cpu_supports("x86-64-v3");
  if (isa == CpuIsa::Avx512) return __builtin_cpu_supports("x86-64-v4");
#endif
  return false;
}

CpuIsa best_supported_isa() {
  CpuIsa best = CpuIsa::Baseline;
  for (CpuIsa i : built_isas())
    if (cpu_supports(i) && int(i) > int(best)) best = i;
  return best;
}

CpuIsa choose_isa(const char* forced, CpuIsa best) {
  if (!forced) return best;
  std::string v = forced;
  for (char& c : v) c = char(std::tolower(static_cast<unsigned char>(c)));
  const std::vector<CpuIsa> built = built_isas();
  for (CpuIsa i : built) {
    if (isa_name(i) != v) continue;
    if (int(i) > int(best))
      throw InputError("HAPTIC_CPU_ISA='" + std::string(forced) + "': this CPU runs at most " +
                       isa_name(best));
    return i;
  }
  std::string names;
  for (CpuIsa i : built) names += (names.empty() ? "" : ", ") + isa_name(i);
  throw InputError("HAPTIC_CPU_ISA='" + std::string(forced) + "': expected one of " + names);
}

CpuIsa cpu_isa() {
  // A function-local static: thread-safe, and an invalid HAPTIC_CPU_ISA throws at every use.
  static const CpuIsa chosen = choose_isa(std::getenv("HAPTIC_CPU_ISA"), best_supported_isa());
  return chosen;
}

std::string bf16_unit_name(CpuBf16 u) {
  switch (u) {
    case CpuBf16::AmxBf16: return "amx_bf16";
    case CpuBf16::Avx512Bf16: return "avx512_bf16";
    case CpuBf16::None: break;
  }
  return "none";
}

CpuBf16 cpu_native_bf16() {
#if HAPTIC_ISA_X86
  if (!cpu_supports(CpuIsa::Avx512)) return CpuBf16::None;
  unsigned a, b, c, d;
  if (!__get_cpuid_count(7, 0, &a, &b, &c, &d)) return CpuBf16::None;
  const unsigned max_sub = a;
  const bool amx = (d >> 22) & 1u && (d >> 24) & 1u;  // AMX-BF16 and AMX-TILE
  bool avx512_bf16 = false;
  if (max_sub >= 1 && __get_cpuid_count(7, 1, &a, &b, &c, &d)) avx512_bf16 = (a >> 5) & 1u;
  if (amx) return CpuBf16::AmxBf16;
  if (avx512_bf16) return CpuBf16::Avx512Bf16;
#endif
  return CpuBf16::None;
}

std::string cpu_model_name() {
  std::ifstream f("/proc/cpuinfo");
  std::string line;
  while (std::getline(f, line))
    if (line.rfind("model name", 0) == 0) {
      const auto p = line.find(':');
      if (p != std::string::npos && line.find_first_not_of(' ', p + 1) != std::string::npos)
        return line.substr(line.find_first_not_of(' ', p + 1));
    }
  return "unknown CPU";
}

}  // namespace haptic::ref
