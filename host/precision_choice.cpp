#include "host/precision_choice.h"

#include "model/network.h"
#include "model/ref/bf16_probe.h"

#include <algorithm>
#include <cstdio>

namespace haptic {

void add_precision_options(CLI::App& c, std::string& precision) {
  CLI::Option* p = c.add_option(
      "--precision", precision,
      "matrix products in f32 (default), f16 (Vulkan: fp16 weights), bf16 (cpu: bf16 products, "
      "float32 sums) or auto (bf16 on a CPU with AMX or AVX512-BF16 where it measures faster, "
      "else f32)");
  p->check(CLI::IsMember({"f32", "f16", "bf16", "auto"}));
  c.add_flag_callback("--f16", [&precision] { precision = "f16"; },
                      "the same as --precision f16 (Vulkan: round float32 weights to fp16 on the device, "
                      "halving device memory)")
      ->excludes(p);
}

void check_precision_backend(const std::string& requested, const std::string& backend) {
  if (requested == "auto" || requested == "f32") return;
  // make_network's own check, made before detection or loading.
  check_precision(parse_backend(backend), parse_precision(requested));
}

PrecisionChoice choose_precision(const std::string& requested, const std::string& backend,
                                 ref::CpuBf16 native, const std::function<double()>& measure) {
  if (requested != "auto") {
    precision_name(parse_precision(requested));  // an unknown name is an InputError
    check_precision_backend(requested, backend);
    return {requested, requested == "f32" ? "--precision f32 (the default, or asked for)"
                                          : "asked for (--precision " + requested + ")"};
  }
  if (backend != "cpu")
    return {"f32", "auto: f32 on Vulkan (fp16 weights move the joints by ~2 mm: only when asked for)"};
  if (native == ref::CpuBf16::None)
    return {"f32", "auto: this CPU has no bf16 units (AMX-BF16 or AVX512-BF16), where bf16 would "
                   "only be emulated at float32's speed"};
  const double s = measure();
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.2fx", s);
  const std::string unit = ref::bf16_unit_name(native);
  if (s > kBf16MinSpeedup)
    return {"bf16", "auto: the CPU has " + unit + " and the bf16 product measured " + buf + " float32's speed"};
  return {"f32", "auto: the CPU has " + unit + " but the bf16 product measured only " + buf +
                     " float32's speed"};
}

PrecisionChoice resolve_precision(std::string& precision, const std::string& backend,
                                  const ModelConfig& c, bool quiet) {
  const bool asked_auto = precision == "auto";
  // The ViT's MLP, its widest product and most of its time, at the table's largest row count.
  const int M = std::min(512, 2 * c.vit.tokens());
  const PrecisionChoice pc = choose_precision(precision, backend, ref::cpu_native_bf16(), [&] {
    return ref::measure_bf16_speedup(M, c.vit.mlp_dim, c.vit.embed_dim);
  });
  if (asked_auto && !quiet) std::fprintf(stderr, "haptic: precision %s (%s)\n", pc.precision.c_str(), pc.why.c_str());
  precision = pc.precision;
  return pc;
}

}  // namespace haptic
