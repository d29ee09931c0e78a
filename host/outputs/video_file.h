#pragma once
// An .mp4 that appears whole or not at all: frames go to a hidden temporary in the same folder
// (its name ends in .mp4, since OpenCV picks the container from the extension), which is
// flushed to disk and renamed over `path` by finish(). Dropping the writer unfinished, e.g.
// through an exception, removes the temporary.
//
// Codec: H.264 ('avc1', which browsers and most players play) when the OpenCV build's FFmpeg
// has an encoder for it, else MPEG-4 part 2 ('mp4v'). Both store 4:2:0 colour, so an odd width
// or height loses its last column or row; we crop it ourselves so the size is predictable.
#include <opencv2/core.hpp>
#include <opencv2/videoio.hpp>

#include <string>

namespace haptic {

class Mp4Writer {
 public:
  // Throws InputError naming `path` when no writer opens (e.g. the folder does not exist).
  Mp4Writer(const std::string& path, cv::Size frame_size, double fps);
  ~Mp4Writer();
  Mp4Writer(const Mp4Writer&) = delete;
  Mp4Writer& operator=(const Mp4Writer&) = delete;

  // bgr: CV_8UC3 of the frame size given at construction.
  void write(const cv::Mat& bgr);
  void finish();

  cv::Size output_size() const { return out_size_; }
  const std::string& codec() const { return codec_; }
  int frames_written() const { return frames_; }

 private:
  std::string path_, tmp_, codec_;
  cv::Size size_, out_size_;
  cv::VideoWriter writer_;
  int frames_ = 0;
  bool done_ = false;
};

}  // namespace haptic
