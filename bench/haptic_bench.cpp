// haptic_bench: the `haptic bench` benchmark without the haptic program (no OpenCV), for a
// bare GPU machine. Same options, same output (bench/lib).
#include "bench/lib/bench.h"
#include "engine/coverage.h"
#include "model/io/array.h"

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>

using namespace haptic;

int main(int argc, char** argv) {
  std::atexit(hvk::append_coverage_log);  // HAPTIC_COVERAGE_LOG: tools/vk_coverage.sh
  bench::Options o;
  auto need = [&](int& i) -> std::string {
    if (i + 1 >= argc) {
      std::fprintf(stderr, "haptic_bench: %s needs a value\n", argv[i]);
      std::exit(2);
    }
    return argv[++i];
  };
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--quick") o.quick = true;
    else if (a == "--json") o.json = need(i);
    else if (a == "--repeats") o.repeats = std::stoi(need(i));
    else if (a == "--filter") o.filter = need(i);
    else if (a == "--images") o.images = std::stoi(need(i));
    else if (a == "--model") o.model = need(i);
    else if (a == "--e2e-windows") o.e2e_windows = std::stoi(need(i));
    else if (a == "--linearity-windows") o.linearity_windows = std::stoi(need(i));
    else if (a == "--skip-kernels") o.kernels = false;
    else if (a == "--skip-e2e") o.e2e = false;
    else if (a == "--skip-cpu-e2e") o.cpu_e2e = false;
    else if (a == "--skip-vulkan-e2e") o.vulkan_e2e = false;
    else if (a == "--vulkan-e2e-on-cpu-device") o.vulkan_e2e_on_cpu_device = true;
    else if (a == "--skip-torch") o.torch = false;
    else if (a == "--skip-detector") o.detector = false;
    else if (a == "--detector-models") o.detector_models = need(i);
    else if (a == "--python") o.python = need(i);
    else if (a == "--torch-script") o.torch_script = need(i);
    else if (a == "--torch-device") o.torch_device = need(i);
    else if (a == "--device") o.device.device_index = uint32_t(std::stoul(need(i)));
    else if (a == "--help" || a == "-h") {
      std::printf(
          "usage: haptic_bench [--quick] [--json FILE] [--repeats N] [--filter OP] [--images N]\n"
          "  [--model released|small] [--e2e-windows N] [--linearity-windows N] [--skip-kernels]\n"
          "  [--skip-e2e]"
          " [--skip-cpu-e2e] [--skip-vulkan-e2e] [--vulkan-e2e-on-cpu-device] [--skip-torch]\n"
          "  [--python PATH] [--torch-script PATH] [--torch-device cpu|cuda] [--device N]\n"
          "  [--skip-detector] [--detector-models DIR]\n"
          "Kernels at the released model's shapes and the model end to end, Vulkan vs the CPU\n"
          "path vs PyTorch, then the hand detector's models (palm detection, landmarks) on the\n"
          "CPU path (1 thread, all), Vulkan and the independent tfjs-tflite runner, and the\n"
          "tracker's frame against the network's, in one run (see `haptic bench --help`).\n"
          "Exit status 3 when a kernel row ran above its device's measured peak (FAIL rows).\n");
      return 0;
    } else {
      std::fprintf(stderr, "haptic_bench: unknown argument '%s' (see --help)\n", a.c_str());
      return 2;
    }
  }
  try {
    return bench::run(o);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "haptic_bench: error: %s\n", e.what());
    return 1;
  }
}
