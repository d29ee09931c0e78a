#pragma once
// A progress line on stderr for long work: done / total, rate, ETA. Redrawn at most a few
// times a second, only when stderr is a terminal or every 10 % otherwise; silent when quiet.
#include <chrono>
#include <string>

namespace haptic {

class Progress {
 public:
  Progress(std::string what, int64_t total, bool quiet, std::string unit = "frames");
  void update(int64_t done);
  void finish();

 private:
  std::string what_, unit_;
  int64_t total_;
  bool quiet_, tty_;
  std::chrono::steady_clock::time_point start_, last_;
  int last_decile_ = -1;
  bool drawn_ = false;
};

}  // namespace haptic
