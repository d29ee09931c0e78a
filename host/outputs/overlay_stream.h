#pragma once
// overlay.mp4 drawn and encoded on a worker thread while the network runs (issue 15: at 4K,
// writing the overlay after the network took 301 of 344 s). The decoder hands over each frame
// as it decodes it (shared, not copied); the worker scales it to the overlay's size at once,
// so only small frames wait for their results, and a frame is drawn and encoded as soon as
// the network's results for it are known. Same pixels as write_overlay_video.
#include "host/outputs/overlay_video.h"

#include <opencv2/core.hpp>

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <exception>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

namespace haptic {

class Mp4Writer;

// A track's constant drawing data.
struct OverlayTrack {
  std::vector<int64_t> faces;  // already in the output winding (faces_for_side)
  Intrinsics intr;
  int V = 0;
};

class OverlayStream {
 public:
  // The video is W x H at `fps`; tracks[i] is drawn in colour i. Opens the writer (InputError
  // naming `path` when it cannot) and starts the worker.
  OverlayStream(const std::string& path, int W, int H, int64_t frames, double fps, int max_side,
                std::vector<OverlayTrack> tracks);
  // Without finish(): stops the worker and removes the temporary (nothing is written).
  ~OverlayStream();
  OverlayStream(const OverlayStream&) = delete;
  OverlayStream& operator=(const OverlayStream&) = delete;

  // Frame f of the video, 8-bit RGB of the video's size, in frame order; not modified.
  void add_frame(int64_t f, const cv::Mat& rgb);
  // The camera-space vertices of frame f per track (an empty vector: no hand drawn for that
  // track) and whether each one's box was interpolated. Any order.
  void add_result(int64_t f, std::vector<std::vector<float>> vertices, std::vector<uint8_t> interpolated);

  // Waits until every frame is drawn and encoded, then renames the video into place. Rethrows
  // the worker's error. Every frame must have been given with its result.
  void finish();
  int64_t frames_written() const { return written_.load(); }
  // The worker has stopped: every frame written, or an error that finish() rethrows.
  bool stopped() const { return stopped_.load(); }
  int64_t frames() const { return frames_; }
  cv::Size size() const { return out_size_; }

 private:
  struct Result {
    std::vector<std::vector<float>> vertices;
    std::vector<uint8_t> interpolated;
  };
  void work();
  void fail_if_broken();

  std::string path_;
  cv::Size video_size_, out_size_;
  int64_t frames_;
  std::vector<OverlayTrack> tracks_;
  std::unique_ptr<Mp4Writer> writer_;  // the worker alone writes through it

  std::mutex mu_;
  std::condition_variable cv_work_, cv_space_;
  std::deque<std::pair<int64_t, cv::Mat>> incoming_;  // full-size frames not yet scaled
  std::map<int64_t, cv::Mat> small_;                  // scaled frames waiting for results
  std::map<int64_t, Result> results_;
  bool closing_ = false, abandon_ = false;
  std::exception_ptr error_;
  std::atomic<int64_t> written_{0};
  std::atomic<bool> stopped_{false};
  std::thread worker_;
};

}  // namespace haptic
