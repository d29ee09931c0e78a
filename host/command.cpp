#include "host/command.h"

namespace haptic {

namespace {
std::vector<std::pair<std::string, std::function<void(CLI::App&)>>>& registry() {
  static std::vector<std::pair<std::string, std::function<void(CLI::App&)>>> r;
  return r;
}
}  // namespace

Command::Command(std::string name, std::function<void(CLI::App&)> setup) {
  registry().emplace_back(std::move(name), std::move(setup));
}

const std::vector<std::pair<std::string, std::function<void(CLI::App&)>>>& commands() {
  return registry();
}

}  // namespace haptic
