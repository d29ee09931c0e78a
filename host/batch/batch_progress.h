#pragma once
// The batch's progress on stderr: one line per finished or failed video, and a status line
// (videos and frames done, frames/s, ETA) redrawn a few times a second on a terminal, every 10 s
// in a log file. Thread-safe. It writes through its own copy of the stderr descriptor, so the
// muting of stderr while a video is opened (host/video_source.cpp) never swallows it.
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <mutex>
#include <string>

namespace haptic {

class BatchProgress {
 public:
  BatchProgress(int videos, bool quiet);
  ~BatchProgress();
  // A video's frame count became known (for the ETA of the rest).
  void planned(int64_t frames);
  void frames_done(int64_t frames);
  void video_done(const std::string& name, int64_t frames, int tracks, double seconds);
  // `frames_left`: the frames of its plan that will now never be done, or -1 when the video
  // failed before its frames were known.
  void video_failed(const std::string& name, const std::string& error, int64_t frames_left);
  // A video this process does not compute after all (another process holds or finished it).
  void video_skipped(const std::string& name, const std::string& why);
  void note(const std::string& line);
  void finish();

 private:
  void draw_locked(bool force);
  void line_locked(const std::string& s);
  std::mutex mu_;
  FILE* out_ = nullptr;
  bool quiet_, tty_ = false, drawn_ = false;
  int videos_, done_ = 0, failed_ = 0, skipped_ = 0, planned_videos_ = 0, failed_unplanned_ = 0;
  int64_t frames_known_ = 0, frames_done_ = 0;
  int64_t last_drawn_ = -1;  // videos finished and frames done at the last status line
  std::chrono::steady_clock::time_point start_, last_;
};

}  // namespace haptic
