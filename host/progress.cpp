#include "host/progress.h"

#include <cstdio>
#include <unistd.h>

namespace haptic {

Progress::Progress(std::string what, int64_t total, bool quiet, std::string unit)
    : what_(std::move(what)), unit_(std::move(unit)), total_(total), quiet_(quiet),
      tty_(isatty(fileno(stderr))), start_(std::chrono::steady_clock::now()), last_(start_) {}

void Progress::update(int64_t done) {
  if (quiet_ || total_ <= 0) return;
  auto now = std::chrono::steady_clock::now();
  const int decile = int(10 * done / total_);
  if (tty_ ? (now - last_ < std::chrono::milliseconds(250) && done < total_) : decile == last_decile_)
    return;
  last_ = now;
  last_decile_ = decile;
  const double s = std::chrono::duration<double>(now - start_).count();
  const double rate = s > 0 ? done / s : 0;
  const double eta = rate > 0 ? (total_ - done) / rate : 0;
  const int width = 24, fill = int(width * done / total_);
  std::string bar(size_t(fill), '#');
  bar.resize(size_t(width), '.');
  std::fprintf(stderr, "%s%s [%s] %lld/%lld %s, %.2f %s/s, ETA %.0f s%s", tty_ ? "\r" : "",
               what_.c_str(), bar.c_str(), (long long)done, (long long)total_, unit_.c_str(), rate,
               unit_.c_str(), eta, tty_ ? "   " : "\n");
  std::fflush(stderr);
  drawn_ = true;
}

void Progress::finish() {
  if (quiet_) return;
  update(total_);
  if (tty_ && drawn_) std::fputc('\n', stderr);
}

}  // namespace haptic
