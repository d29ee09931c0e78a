#pragma once
// Frames of a video file (anything Debian's OpenCV reads: mp4, avi, mkv, ...) or of a folder of
// images sorted by name, decoded in order as RGB.
#include <opencv2/core.hpp>

#include <cstdint>
#include <memory>
#include <string>
#include <utility>
#include <vector>

namespace cv { class VideoCapture; }

namespace haptic {

// Frames the caller holds in memory (the Python module's arrays): `count` frames of
// height x width 8-bit RGB, C order (count, height, width, 3) with no gaps. Not copied: the
// memory must outlive the VideoSource and stay unchanged while it is read.
struct FrameArray {
  const uint8_t* rgb = nullptr;
  int64_t count = 0;
  int width = 0, height = 0;
  double fps = 30;
  std::string name = "frames";  // what messages call the video
};

class VideoSource {
 public:
  // Opens the video or folder and counts its frames (a video is read through once, since
  // container frame counts are often wrong). Errors name the path and what was found.
  // skip_bad_images: in an image folder, an image that does not decode (or a JPEG cut short)
  // becomes a black frame listed in bad_frames() instead of an error; its frame is marked
  // invalid in the outputs. Video files are never skipped: their frames decode in sequence.
  explicit VideoSource(const std::string& path, bool skip_bad_images = false);
  // Frames in memory (InputError naming frames.name for an empty or zero-sized array). Each
  // frame is copied out on next(), so callers may modify what they get, as with a file.
  explicit VideoSource(const FrameArray& frames);
  ~VideoSource();

  int64_t frames() const { return frames_; }
  int width() const { return width_; }
  int height() const { return height_; }
  double fps() const { return fps_; }
  const std::string& path() const { return path_; }
  // An image folder's files in frame order (empty for a video file).
  const std::vector<std::string>& images() const { return images_; }
  // The frame count the container declares (0: unknown), against frames(), the count that
  // decodes: a declared count above frames() means the file is damaged or cut short.
  int64_t declared_frames() const { return declared_; }
  // Frames of an image folder that were skipped (skip_bad_images), with why, in frame order.
  const std::vector<std::pair<int64_t, std::string>>& bad_frames() const { return bad_; }
  bool is_bad(int64_t frame) const;

  // Rewinds to the first frame.
  void restart();
  // The next frame as 8-bit RGB; false after the last. A frame that cannot be decoded, or a
  // video that ends before the counted frames, is an InputError naming the frame: results for
  // a video that cannot be read whole would not line up with its boxes.
  bool next(cv::Mat& rgb);
  int64_t position() const { return pos_; }

 private:
  std::string path_;
  std::vector<std::string> images_;  // folder mode
  size_t sized_by_ = 0;              // the image the folder's frame size comes from
  std::unique_ptr<cv::VideoCapture> cap_;
  const uint8_t* memory_ = nullptr;  // FrameArray mode
  int64_t frames_ = 0, pos_ = 0, declared_ = 0;
  bool skip_bad_ = false;
  std::vector<std::pair<int64_t, std::string>> bad_;
  int width_ = 0, height_ = 0;
  double fps_ = 30;
};

}  // namespace haptic
