#pragma once
// Golden outputs of the four MediaPipe Hands models from the independent runner, for the
// GoogleTest tests: runs tests/py/detector_goldens.py once per process into a temporary folder
// (about 30 s here) and reads its npz files with model/io/npz. When the script skips (exit 77:
// runner or models missing outside CI) the test skips with its message; with CI=true the script
// fails instead, and so does the test.
//
//   HAPTIC_REQUIRE_DETECTOR_GOLDENS(g, "palm_detection_full");
//   const haptic::Array& x = haptic::require(g.arrays, "input", {-1, 192, 192, 3}, g.path);
//   g.labels[i]  // "photo:hands.jpg", "synthetic:ramp", ... (see detector_goldens.py)
#include "model/io/npz.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <system_error>
#include <vector>

#include <sys/wait.h>
#include <unistd.h>

namespace haptic::test {

struct DetectorGoldens {
  std::string path;                 // the .npz
  ArrayMap arrays;                  // input, Identity..., letterbox (palm) or roi (landmark)
  std::vector<std::string> labels;  // one per input row
};

// The folder holding <model>.npz for all four models, or "" with `why` set when it skipped.
inline const std::string& detector_goldens_dir(std::string& why) {
  // The folder goes when the process ends, unless the script failed (its log stays to read).
  struct Owned {
    std::string dir, reason;
    ~Owned() {
      std::error_code ec;
      if (!dir.empty()) std::filesystem::remove_all(dir, ec);
    }
  };
  static Owned owned;
  std::string& dir = owned.dir;
  std::string& reason = owned.reason;
  static bool done = false;
  if (!done) {
    done = true;
    const char* src = std::getenv("HAPTIC_SOURCE");
    const char* py = std::getenv("HAPTIC_PYTHON");
    if (!src) {
      reason = "HAPTIC_SOURCE not set (ctest sets it)";
    } else {
      std::filesystem::path d = std::filesystem::temp_directory_path() /
                                ("haptic_detector_goldens_" + std::to_string(::getpid()));
      std::filesystem::create_directories(d);
      const std::string log = (d / "log.txt").string();
      const std::string cmd = std::string(py ? py : "/usr/bin/python3") + " '" + src +
                              "/tests/py/detector_goldens.py' --out '" + d.string() + "' > '" +
                              log + "' 2>&1";
      const int status = std::system(cmd.c_str());
      const int code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
      if (code == 0) dir = d.string();
      else {
        // Its last line says why (the SKIP: message, or the exception).
        std::ifstream f(log);
        std::string line, last;
        while (std::getline(f, line))
          if (!line.empty()) last = line;
        reason = "tests/py/detector_goldens.py exited " + std::to_string(code) + ": " + last +
                 " (log: " + log + ")";
      }
      if (code != 0 && code != 77) ADD_FAILURE() << reason;
    }
  }
  why = reason;
  return dir;
}

inline DetectorGoldens load_detector_goldens(const std::string& dir, const std::string& model) {
  DetectorGoldens g;
  g.path = dir + "/" + model + ".npz";
  g.arrays = read_npz(g.path);
  const auto strings = read_npz_strings(g.path);
  auto it = strings.find("labels_json");
  if (it == strings.end()) throw InputError(g.path + ": missing member 'labels_json'");
  g.labels = nlohmann::json::parse(it->second).get<std::vector<std::string>>();
  return g;
}

#define HAPTIC_REQUIRE_DETECTOR_GOLDENS(var, model)                                      \
  std::string var##_why;                                                                 \
  const std::string& var##_dir = ::haptic::test::detector_goldens_dir(var##_why);        \
  if (var##_dir.empty()) GTEST_SKIP() << "detector goldens unavailable: " << var##_why;  \
  const ::haptic::test::DetectorGoldens var = ::haptic::test::load_detector_goldens(var##_dir, model)

}  // namespace haptic::test
