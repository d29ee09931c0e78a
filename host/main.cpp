// haptic: 4D hand trajectories from monocular video (HaPTIC) on any Vulkan device.
#include "host/command.h"
#include "host/signals.h"

#include <algorithm>
#include <cstdio>
#include <exception>

int main(int argc, char** argv) {
  haptic::install_signal_cleanup();
  CLI::App app{"haptic: 4D hand trajectories from monocular videos (HaPTIC) on Vulkan"};
  app.require_subcommand(1);
  auto cmds = haptic::commands();
  std::sort(cmds.begin(), cmds.end(), [](auto& a, auto& b) { return a.first < b.first; });
  for (auto& [name, setup] : cmds) setup(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "haptic: error: %s\n", e.what());
    return 1;
  }
  return 0;
}
