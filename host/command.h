#pragma once
// Each `haptic <command>` lives in its own host/cmd_<command>.cpp and registers itself here with
// a static Command object, so main.cpp never lists them.
#include <CLI/CLI.hpp>

#include <functional>
#include <string>
#include <vector>

namespace haptic {

struct Command {
  // `setup` adds the subcommand to the app, with its options and a callback that does the work.
  // A callback reports failure by throwing (InputError for the user's input); main turns that
  // into one error line and a non-zero exit.
  Command(std::string name, std::function<void(CLI::App&)> setup);
};

const std::vector<std::pair<std::string, std::function<void(CLI::App&)>>>& commands();

}  // namespace haptic
