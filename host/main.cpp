// haptic: 4D hand trajectories from monocular video (HaPTIC) on any Vulkan device.
#include "engine/coverage.h"
#include "host/command.h"
#include "host/nearest_name.h"
#include "host/signals.h"

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <string>
#include <vector>

namespace {

// The signal handlers go in before main runs (static initialisation of the program, after its
// libraries'), so a signal that arrives while the process starts up already finds them: under
// load the first half second can pass before main (issue 15: a flaky SIGTERM test).
[[gnu::constructor(101)]] void install_signal_handlers_early() { haptic::install_signal_cleanup(); }

// Usage errors (a wrong command, option or value) exit 2, like other Unix tools; failures of the
// work itself (bad input files, a device error) exit 1.
constexpr int kUsageError = 2;

int usage_error(const std::string& msg, const std::string& help) {
  std::fprintf(stderr, "haptic: error: %s (see `%s --help`)\n", msg.c_str(), help.c_str());
  return kUsageError;
}

// The option names a subcommand knows, spelt as on the command line ("--video", "-q").
std::vector<std::string> option_names(const CLI::App& sub) {
  std::vector<std::string> names{"--help"};
  for (const CLI::Option* o : sub.get_options()) {
    for (const auto& l : o->get_lnames()) names.push_back("--" + l);
    for (const auto& s : o->get_snames()) names.push_back("-" + s);
  }
  return names;
}

// Why CLI11 refused the arguments, in our words where we can say more.
// An unknown option is reported before anything else (CLI11 would first say that a required
// option is missing when it is only misspelt: `--vidoe`).
std::string describe(const CLI::ParseError& e, CLI::App& app, int argc, char** argv, std::string* help) {
  CLI::App* sub = nullptr;
  if (argc >= 2) {
    try {
      sub = app.get_subcommand(std::string(argv[1]));
    } catch (const CLI::OptionNotFound&) {
    }
  }
  *help = sub ? "haptic " + sub->get_name() : "haptic";
  if (sub) {
    const std::vector<std::string> known = option_names(*sub);
    for (int i = 2; i < argc; ++i) {
      std::string a = argv[i];
      if (a == "--") break;
      if (a.size() < 2 || a[0] != '-' || (a[1] >= '0' && a[1] <= '9') || a[1] == '.') continue;
      a = a.substr(0, a.find('='));
      if (std::find(known.begin(), known.end(), a) != known.end()) continue;
      std::string m = "unknown option " + a + " for `haptic " + sub->get_name() + "`";
      const std::string near = haptic::nearest_name(a, known);
      if (!near.empty()) m += " (did you mean " + near + "?)";
      return m;
    }
  }
  std::string m = e.what();
  if (m.empty()) m = e.get_name();
  return m;
}

}  // namespace

int main(int argc, char** argv) {
  haptic::install_signal_cleanup();
  std::atexit(hvk::append_coverage_log);  // HAPTIC_COVERAGE_LOG: tools/vk_coverage.sh
  CLI::App app{"haptic: 4D hand trajectories from monocular videos (HaPTIC) on Vulkan"};
  app.require_subcommand(1);
  auto cmds = haptic::commands();
  std::sort(cmds.begin(), cmds.end(), [](auto& a, auto& b) { return a.first < b.first; });
  for (auto& [name, setup] : cmds) setup(app);
  app.footer("Every command: `haptic <command> --help` lists its options and their defaults. "
             "Exit status: 0 done, 1 failed (bad input, device), 2 usage error.");

  std::vector<std::string> names;
  for (auto& [name, setup] : cmds) names.push_back(name);
  if (argc < 2) return usage_error("no command given; one of: " + [&] {
    std::string s;
    for (const auto& n : names) s += (s.empty() ? "" : ", ") + n;
    return s;
  }(), "haptic");
  if (argv[1][0] != '-' && std::find(names.begin(), names.end(), argv[1]) == names.end()) {
    std::string m = std::string("unknown command '") + argv[1] + "'";
    const std::string near = haptic::nearest_name(argv[1], names);
    if (!near.empty()) m += " (did you mean '" + near + "'?)";
    return usage_error(m, "haptic");
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::string help;
    const std::string m = describe(e, app, argc, argv, &help);
    return usage_error(m, help);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "haptic: error: %s\n", e.what());
    return 1;
  }
  return 0;
}
