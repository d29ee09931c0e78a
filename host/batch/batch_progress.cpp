#include "host/batch/batch_progress.h"

#include <algorithm>

#include <unistd.h>

namespace haptic {

namespace {
using Clock = std::chrono::steady_clock;
}

BatchProgress::BatchProgress(int videos, bool quiet) : quiet_(quiet), videos_(videos) {
  start_ = last_ = Clock::now();
  if (quiet_) return;
  std::fflush(stderr);
  const int fd = dup(fileno(stderr));
  if (fd >= 0) out_ = fdopen(fd, "w");
  if (!out_) {
    if (fd >= 0) close(fd);
    quiet_ = true;
    return;
  }
  tty_ = isatty(fd);
}

BatchProgress::~BatchProgress() {
  if (out_) std::fclose(out_);
}

void BatchProgress::planned(int64_t frames) {
  std::lock_guard<std::mutex> lock(mu_);
  frames_known_ += frames;
  ++planned_videos_;
}

void BatchProgress::frames_done(int64_t frames) {
  std::lock_guard<std::mutex> lock(mu_);
  frames_done_ += frames;
  draw_locked(false);
}

void BatchProgress::video_done(const std::string& name, int64_t frames, int tracks, double seconds) {
  std::lock_guard<std::mutex> lock(mu_);
  ++done_;
  char buf[96];
  std::snprintf(buf, sizeof buf, ": %lld frames, %d track(s), %.1f s", (long long)frames, tracks, seconds);
  line_locked("haptic batch: done " + name + buf);
  draw_locked(true);
}

void BatchProgress::video_failed(const std::string& name, const std::string& error, int64_t frames_left) {
  std::lock_guard<std::mutex> lock(mu_);
  ++failed_;
  if (frames_left < 0)
    ++failed_unplanned_;
  else
    frames_known_ -= frames_left;
  line_locked("haptic batch: FAILED " + name + ": " + error);
  draw_locked(true);
}

void BatchProgress::video_skipped(const std::string& name, const std::string& why) {
  std::lock_guard<std::mutex> lock(mu_);
  ++skipped_;
  line_locked("haptic batch: skipped " + name + ": " + why);
  draw_locked(true);
}

void BatchProgress::note(const std::string& line) {
  std::lock_guard<std::mutex> lock(mu_);
  line_locked("haptic batch: " + line);
}

void BatchProgress::finish() {
  std::lock_guard<std::mutex> lock(mu_);
  draw_locked(true);
  if (!quiet_ && tty_ && drawn_) std::fputc('\n', out_);
  if (out_) std::fflush(out_);
  drawn_ = false;
}

void BatchProgress::line_locked(const std::string& s) {
  if (quiet_) return;
  std::fprintf(out_, "%s%s\n", tty_ && drawn_ ? "\r\033[K" : "", s.c_str());
  drawn_ = false;
  std::fflush(out_);
}

void BatchProgress::draw_locked(bool force) {
  if (quiet_) return;
  const auto now = Clock::now();
  const auto gap = tty_ ? std::chrono::milliseconds(250) : std::chrono::milliseconds(10000);
  if (!force && now - last_ < gap) return;
  if (!tty_ && force && done_ + failed_ + skipped_ < videos_) return;  // a log gets the video's own line
  const int64_t state = (int64_t(done_ + failed_ + skipped_) << 40) + frames_done_;
  if (state == last_drawn_ && !tty_) return;
  last_drawn_ = state;
  last_ = now;
  const double s = std::chrono::duration<double>(now - start_).count();
  const double rate = s > 0 ? double(frames_done_) / s : 0;
  // Videos not opened yet are assumed as long as the average of those opened.
  const int unplanned = videos_ - planned_videos_ - failed_unplanned_ - skipped_;
  const double avg = planned_videos_ ? double(frames_known_) / planned_videos_ : 0;
  const double total = double(frames_known_) + unplanned * avg;
  const double eta = rate > 0 ? std::max(0.0, total - double(frames_done_)) / rate : 0;
  std::string failed = failed_ ? " (" + std::to_string(failed_) + " failed)" : "";
  if (skipped_) failed += " (" + std::to_string(skipped_) + " left to other processes)";
  std::fprintf(out_, "%shaptic batch: %d/%d videos%s, %lld/%s%lld frames, %.2f frames/s, ETA %.0f s%s",
               tty_ ? "\r\033[K" : "", done_ + failed_ + skipped_, videos_, failed.c_str(), (long long)frames_done_,
               unplanned > 0 ? "~" : "", (long long)(total + 0.5), rate, eta, tty_ ? "" : "\n");
  std::fflush(out_);
  drawn_ = tty_;
}

}  // namespace haptic
