// `haptic devices`: the Vulkan devices found, the features that matter to the engine, and which
// one a run would use (discrete, then integrated, then virtual, then CPU; --device N or
// HAPTIC_VK_DEVICE override), and the kernel self-check on that device: per kernel family the
// variant a run uses and what each one tried did against the CPU reference; then the CPU path's
// GEMM libraries and the per-shape choices measured on this machine. HAPTIC_VK_PROFILE and
// HAPTIC_VK_DISABLE (engine/device_profile.h) show here as the device's features and profile.
#include "engine/context.h"
#include "host/command.h"
#include "model/ops/device.h"
#include "model/ops/kernel_self_check.h"
#include "model/ref/gemm.h"
#include "model/ref/gemm_table.h"

#include <cstdio>
#include <memory>
#include <optional>

namespace haptic {
namespace {

std::string mib(uint64_t b) { return std::to_string(b >> 20) + " MiB"; }

// The CPU path's GEMM: the libraries, and the per-shape choices this machine's table holds.
void list_cpu_gemm() {
  std::printf("cpu path: %s\n", ref::gemm_description().c_str());
  if (ref::forced_gemm_backend()) return;
  ref::GemmTable& t = ref::GemmTable::instance();
  t.refresh();
  const auto entries = t.entries();
  std::printf("GEMM table %s: %zu shapes\n", t.path().empty() ? "(in memory)" : t.path().c_str(),
              entries.size());
  for (const auto& [key, m] : entries) {
    std::printf("  %-22s %-9s", key.c_str(), ref::gemm_backend_name(m.best));
    for (const auto& [lib, g] : m.gflops) std::printf(" %s %.1f", lib.c_str(), g);
    std::printf(" GFLOP/s at %d rows\n", m.measured_m);
  }
}

void list_devices(std::optional<uint32_t> want) {
  auto devs = hvk::Context::list_devices();
  hvk::ContextOptions o;
  o.device_index = want;
  uint32_t chosen = hvk::Context::choose_device(devs, o);
  for (const auto& d : devs) {
    std::printf("%s[%u] %s (%s)\n", d.index == chosen ? "* " : "  ", d.index, d.name.c_str(),
                d.type.c_str());
    std::printf("      driver: %s, Vulkan %u.%u.%u\n", d.driver.empty() ? "?" : d.driver.c_str(),
                VK_API_VERSION_MAJOR(d.api_version), VK_API_VERSION_MINOR(d.api_version),
                VK_API_VERSION_PATCH(d.api_version));
    std::printf("      16-bit storage: %s, shaderFloat16: %s, cooperative matrix: KHR %s, NV fp16 matmul %s\n",
                d.storage_16bit ? "yes" : "no", d.shader_float16 ? "yes" : "no",
                d.cooperative_matrix ? "advertised" : "no",
                d.coop_matmul_f16 ? "used" : "no");
    std::printf("      subgroup size: %u (arithmetic %s), max shared memory: %u bytes, max workgroup: %u\n",
                d.subgroup_size, d.subgroup_arithmetic ? "yes" : "no", d.max_shared_memory,
                d.max_workgroup_invocations);
    std::printf("      texel buffers: %s, up to %u texels\n", d.texel_buffers ? "yes" : "no (formats missing)",
                d.max_texel_elements);
    std::printf("      device-local heaps: %s, other heaps: %s, max storage buffer: %s\n",
                mib(d.device_local_bytes).c_str(), mib(d.host_bytes).c_str(),
                mib(d.max_storage_buffer_range).c_str());
    std::printf("      timestamps: %s\n", d.timestamps ? "yes" : "no");
    std::printf("      profile: %s (kernels shaped for a %s)\n", d.profile.c_str(),
                d.cpu_kernels ? "CPU device" : "GPU");
  }
  std::printf("using device %u (* above)%s\n", chosen,
              want ? " as asked by --device" : std::getenv("HAPTIC_VK_DEVICE") ? " from HAPTIC_VK_DEVICE" : "");
  // The set-up a run does: opening the device runs its self-check (a fallback prints its line
  // on stderr; a family with no agreeing kernel throws, which the command reports).
  o.device_index = chosen;
  ops::Device dev(o);
  const ops::SelfCheck& s = ops::self_check(dev);
  std::printf("kernel self-check on device %u against the CPU reference (%.0f ms, profile %s, device memory %s):\n",
              chosen, s.ms, dev.ctx().info().profile.c_str(),
              dev.ctx().forbid_device_mapping() ? "never mapped (staging)" : "mapped where the device allows");
  for (const auto& f : s.families) std::printf("  %s\n", ops::describe(f).c_str());
  list_cpu_gemm();
}

const Command kDevices("devices", [](CLI::App& app) {
  auto* c = app.add_subcommand("devices", "list the Vulkan devices and which one is used");
  auto dev = std::make_shared<int>(-1);
  c->add_option("--device", *dev, "device index to use (default: best by type)");
  c->callback([dev] {
    list_devices(*dev >= 0 ? std::optional<uint32_t>(uint32_t(*dev)) : std::nullopt);
  });
});

}  // namespace
}  // namespace haptic
