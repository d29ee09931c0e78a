#include "host/video_source.h"

#include "model/io/array.h"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <mutex>

#include <fcntl.h>
#include <unistd.h>

namespace haptic {

namespace fs = std::filesystem;

namespace {
bool is_image(const fs::path& p) {
  std::string e = p.extension().string();
  std::transform(e.begin(), e.end(), e.begin(), ::tolower);
  return e == ".png" || e == ".jpg" || e == ".jpeg" || e == ".bmp" || e == ".tif" ||
         e == ".tiff" || e == ".webp" || e == ".ppm" || e == ".pgm";
}

// FFmpeg and OpenCV's other backends print their own diagnostics on stderr when a file is
// not a video; the user gets one clear error from us instead, so stderr is muted while a file
// is opened and counted. Descriptor 2 belongs to the whole process and `haptic batch` opens
// videos on several threads, so the first opener mutes and the last one restores.
class QuietStderr {
 public:
  QuietStderr() {
    std::lock_guard<std::mutex> lock(mu_);
    if (depth_++ > 0) return;
    std::fflush(stderr);
    saved_ = dup(2);
    int null = open("/dev/null", O_WRONLY);
    if (saved_ >= 0 && null >= 0) dup2(null, 2);
    if (null >= 0) close(null);
  }
  ~QuietStderr() {
    std::lock_guard<std::mutex> lock(mu_);
    if (--depth_ > 0) return;
    std::fflush(stderr);
    if (saved_ >= 0) {
      dup2(saved_, 2);
      close(saved_);
      saved_ = -1;
    }
  }

 private:
  static inline std::mutex mu_;
  static inline int depth_ = 0;
  static inline int saved_ = -1;
};

cv::Mat to_rgb(const cv::Mat& bgr) {
  cv::Mat rgb;
  if (bgr.channels() == 1)
    cv::cvtColor(bgr, rgb, cv::COLOR_GRAY2RGB);
  else if (bgr.channels() == 4)
    cv::cvtColor(bgr, rgb, cv::COLOR_BGRA2RGB);
  else
    cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
  if (rgb.depth() != CV_8U) rgb.convertTo(rgb, CV_8U);
  return rgb;
}
}  // namespace

VideoSource::VideoSource(const std::string& path) : path_(path) {
  std::error_code ec;
  if (!fs::exists(path, ec)) throw InputError(path + ": no such video file or folder");
  if (fs::is_directory(path, ec)) {
    for (const auto& e : fs::directory_iterator(path, ec))
      if (e.is_regular_file() && is_image(e.path())) images_.push_back(e.path().string());
    std::sort(images_.begin(), images_.end());
    if (images_.empty())
      throw InputError(path + ": the folder holds no images (.png, .jpg, .jpeg, .bmp, .tif, .webp)");
    cv::Mat first = cv::imread(images_[0], cv::IMREAD_COLOR);
    if (first.empty()) throw InputError(images_[0] + ": cannot decode the image (frame 0)");
    width_ = first.cols;
    height_ = first.rows;
    frames_ = int64_t(images_.size());
    return;
  }
  {
    QuietStderr quiet;
    cap_ = std::make_unique<cv::VideoCapture>(path, cv::CAP_FFMPEG);
    if (!cap_->isOpened())
      throw InputError(path + ": cannot open the video (not a format OpenCV's FFmpeg reads, or damaged)");
    width_ = int(cap_->get(cv::CAP_PROP_FRAME_WIDTH));
    height_ = int(cap_->get(cv::CAP_PROP_FRAME_HEIGHT));
    double fps = cap_->get(cv::CAP_PROP_FPS);
    if (fps > 0 && fps < 1000) fps_ = fps;
    while (cap_->grab()) ++frames_;
  }
  if (frames_ == 0 || width_ <= 0 || height_ <= 0)
    throw InputError(path + ": the video has no decodable frames");
  restart();
}

VideoSource::~VideoSource() = default;

void VideoSource::restart() {
  pos_ = 0;
  if (cap_) {
    QuietStderr quiet;
    cap_ = std::make_unique<cv::VideoCapture>(path_, cv::CAP_FFMPEG);
    if (!cap_->isOpened()) throw InputError(path_ + ": cannot reopen the video");
  }
}

bool VideoSource::next(cv::Mat& rgb) {
  if (pos_ >= frames_) return false;
  cv::Mat bgr;
  if (cap_) {
    if (!cap_->read(bgr) || bgr.empty())
      throw InputError(path_ + ": frame " + std::to_string(pos_) + " of " +
                       std::to_string(frames_) + " cannot be decoded");
  } else {
    bgr = cv::imread(images_[size_t(pos_)], cv::IMREAD_COLOR);
    if (bgr.empty())
      throw InputError(images_[size_t(pos_)] + ": cannot decode the image (frame " +
                       std::to_string(pos_) + ")");
  }
  if (bgr.cols != width_ || bgr.rows != height_)
    throw InputError(path_ + ": frame " + std::to_string(pos_) + " is " + std::to_string(bgr.cols) +
                     "x" + std::to_string(bgr.rows) + ", the first frame is " +
                     std::to_string(width_) + "x" + std::to_string(height_));
  rgb = to_rgb(bgr);
  ++pos_;
  return true;
}

}  // namespace haptic
