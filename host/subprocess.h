#pragma once
// Runs another program (npm, tar) and waits for it: no shell, so no quoting of paths, and its
// output goes to a file the caller shows only when something went wrong.
#include <string>
#include <vector>

namespace haptic {

struct SubprocessResult {
  bool started = false;  // false: the program was not found or could not be started
  int exit_status = -1;  // its exit status; 128 + N when killed by signal N
  std::string output;    // its stdout and stderr together (the last 64 KiB at most)
};

// argv[0] is looked up on PATH. The child runs in `cwd` (empty: this process's folder) with this
// process's environment.
SubprocessResult run_subprocess(const std::vector<std::string>& argv, const std::string& cwd = "");

}  // namespace haptic
