// `haptic bench`: kernels at the released model's shapes and the released-size model end to
// end, on the Vulkan device and the CPU path, against the device's FMA peak and PyTorch
// (bench/torch_baseline.py) in the same run. The work lives in bench/lib, which
// bench/haptic_bench also runs on machines without OpenCV.
#include "bench/lib/bench.h"
#include "host/cli_checks.h"
#include "host/command.h"

#include <memory>

namespace haptic {
namespace {

const Command kBench("bench", [](CLI::App& app) {
  auto* c = app.add_subcommand("bench", "benchmark kernels, the whole model against PyTorch, and the hand detector");
  auto o = std::make_shared<bench::Options>();
  auto dev = std::make_shared<int>(-1);
  auto skip_kernels = std::make_shared<bool>(false), skip_e2e = std::make_shared<bool>(false),
       skip_cpu = std::make_shared<bool>(false), skip_vk = std::make_shared<bool>(false),
       skip_torch = std::make_shared<bool>(false), skip_detector = std::make_shared<bool>(false);
  c->add_option("--json", o->json, "also write one JSON object per line to this file");
  c->add_flag("--quick", o->quick, "a few kernels, the small model end to end");
  c->add_option("--repeats", o->repeats, "timed runs per kernel (median reported)")
      ->check(whole_number(1, 1 << 20, "at least 1 timed run"));
  c->add_option("--filter", o->filter, "only kernels whose name contains this");
  c->add_option("--images", o->images, "backbone images per kernel matmul (16: one window)")
      ->check(whole_number(1, 1 << 16, "at least 1 image"));
  c->add_option("--model", o->model, "end-to-end model: released (ViT-H) or small")
      ->check(CLI::IsMember({"released", "small"}));
  c->add_option("--e2e-windows", o->e2e_windows, "windows in the sequence after the first")
      ->check(whole_number(0, 1 << 20, "0 or more windows"));
  c->add_option("--linearity-windows", o->linearity_windows,
                "time N windows against 8 N windows on each backend (0: skip)")
      ->check(whole_number(0, 1 << 20, "0 or more windows"));
  c->add_flag("--skip-kernels", *skip_kernels, "no kernel benchmarks");
  c->add_flag("--skip-e2e", *skip_e2e, "no end-to-end runs");
  c->add_flag("--skip-cpu-e2e", *skip_cpu, "no end-to-end run on the CPU path");
  c->add_flag("--skip-vulkan-e2e", *skip_vk, "no end-to-end run on Vulkan");
  c->add_flag("--vulkan-e2e-on-cpu-device", o->vulkan_e2e_on_cpu_device,
              "run the released model on a CPU Vulkan device (lavapipe: many minutes)");
  c->add_flag("--skip-torch", *skip_torch, "no PyTorch baseline");
  c->add_option("--python", o->python, "interpreter with torch for the baseline");
  c->add_option("--torch-script", o->torch_script, "bench/torch_baseline.py to run");
  c->add_option("--torch-device", o->torch_device, "where torch runs: cpu, or cuda (then fp16 and bf16 too)")
      ->check(CLI::IsMember({"cpu", "cuda"}));
  c->add_flag("--skip-detector", *skip_detector,
              "no hand detector rows (palm detection and landmarks on each backend, the tracker's "
              "frame against the network's)");
  c->add_option("--detector-models", o->detector_models,
                "folder of the MediaPipe Hands models (default: HAPTIC_MODELS, then the user cache)");
  c->add_option("--device", *dev, "Vulkan device index (default: best by type)");
  c->callback([=] {
    bench::Options r = *o;
    r.kernels = !*skip_kernels;
    r.e2e = !*skip_e2e;
    r.cpu_e2e = !*skip_cpu;
    r.vulkan_e2e = !*skip_vk;
    r.torch = !*skip_torch;
    r.detector = !*skip_detector;
    if (*dev >= 0) r.device.device_index = uint32_t(*dev);
    if (bench::run(r) != 0) throw std::runtime_error("bench failed");
  });
});

}  // namespace
}  // namespace haptic
