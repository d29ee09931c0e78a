#include "host/video_source.h"

#include "model/io/array.h"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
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

// An image file decoded, or "" and why not. libjpeg decodes a JPEG cut short into an image
// with a grey bottom and only warns on stderr ("Premature end of JPEG file"), so a JPEG must end
// with its end-of-image marker (FF D9; trailing padding bytes allowed) to count as whole.
cv::Mat read_image(const std::string& file, std::string& why) {
  std::ifstream in(file, std::ios::binary);
  std::vector<uchar> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (!in.good() && !in.eof()) {
    why = "cannot read the file";
    return {};
  }
  const bool jpeg = bytes.size() >= 2 && bytes[0] == 0xFF && bytes[1] == 0xD8;
  if (jpeg) {
    size_t end = bytes.size();
    // Some writers pad the file after the marker.
    while (end > 2 && !(bytes[end - 2] == 0xFF && bytes[end - 1] == 0xD9) &&
           (bytes[end - 1] == 0x00 || bytes[end - 1] == '\n' || bytes[end - 1] == '\r'))
      --end;
    if (!(end >= 4 && bytes[end - 2] == 0xFF && bytes[end - 1] == 0xD9)) {
      why = "the JPEG is cut short (no end-of-image marker; " + std::to_string(bytes.size()) + " bytes)";
      return {};
    }
  }
  cv::Mat img;
  {
    QuietStderr quiet;
    if (!bytes.empty()) img = cv::imdecode(bytes, cv::IMREAD_COLOR);
  }
  if (img.empty()) why = bytes.empty() ? "the file is empty" : "cannot decode the image";
  return img;
}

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

VideoSource::VideoSource(const std::string& path, bool skip_bad_images) : path_(path), skip_bad_(skip_bad_images) {
  std::error_code ec;
  if (!fs::exists(path, ec)) throw InputError(path + ": no such video file or folder");
  if (fs::is_directory(path, ec)) {
    for (const auto& e : fs::directory_iterator(path, ec))
      if (e.is_regular_file() && is_image(e.path())) images_.push_back(e.path().string());
    std::sort(images_.begin(), images_.end());
    if (images_.empty())
      throw InputError(path + ": the folder holds no images (.png, .jpg, .jpeg, .bmp, .tif, .webp)");
    // The size comes from the first image that decodes (the first may be a skipped one).
    std::string why;
    for (size_t i = 0; i < images_.size() && width_ == 0; ++i) {
      cv::Mat img = read_image(images_[i], why);
      if (!img.empty()) width_ = img.cols, height_ = img.rows, sized_by_ = i;
      else if (!skip_bad_)
        throw InputError(images_[i] + ": " + why + " (frame " + std::to_string(i) + " of " + path +
                         "; --skip-bad-images skips such frames)");
    }
    if (width_ == 0) throw InputError(path + ": no image of the folder decodes (" + why + ")");
    frames_ = declared_ = int64_t(images_.size());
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
    const double declared = cap_->get(cv::CAP_PROP_FRAME_COUNT);
    if (declared > 0 && declared < 1e9) declared_ = int64_t(declared);
    while (cap_->grab()) ++frames_;
  }
  if (frames_ == 0 || width_ <= 0 || height_ <= 0)
    throw InputError(path + ": the video has no decodable frames");
  restart();
}

VideoSource::VideoSource(const FrameArray& f) : path_(f.name), memory_(f.rgb) {
  if (f.count <= 0 || f.width <= 0 || f.height <= 0 || !f.rgb)
    throw InputError(f.name + ": expected at least one frame of at least 1x1 pixels, got " +
                     std::to_string(f.count) + " frames of " + std::to_string(f.width) + "x" +
                     std::to_string(f.height));
  if (!(f.fps > 0 && f.fps < 1000))
    throw InputError(f.name + ": expected a frame rate in (0, 1000) frames/s, got " + std::to_string(f.fps));
  frames_ = declared_ = f.count;
  width_ = f.width;
  height_ = f.height;
  fps_ = f.fps;
}

VideoSource::~VideoSource() = default;

bool VideoSource::is_bad(int64_t frame) const {
  for (const auto& [f, why] : bad_)
    if (f == frame) return true;
  return false;
}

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
  if (memory_) {
    const size_t frame_bytes = size_t(width_) * size_t(height_) * 3;
    // A fresh Mat each time, as for a file: the previous frame may still be shared (the overlay).
    rgb = cv::Mat(height_, width_, CV_8UC3, const_cast<uint8_t*>(memory_ + size_t(pos_) * frame_bytes)).clone();
    ++pos_;
    return true;
  }
  cv::Mat bgr;
  if (cap_) {
    if (!cap_->read(bgr) || bgr.empty())
      throw InputError(path_ + ": frame " + std::to_string(pos_) + " of " +
                       std::to_string(frames_) + " cannot be decoded");
  } else {
    std::string why;
    bgr = read_image(images_[size_t(pos_)], why);
    if (bgr.empty()) {
      if (!skip_bad_)
        throw InputError(images_[size_t(pos_)] + ": " + why + " (frame " + std::to_string(pos_) + " of " +
                         path_ + "; --skip-bad-images skips such frames and marks them invalid)");
      if (bad_.empty() || bad_.back().first < pos_) bad_.emplace_back(pos_, images_[size_t(pos_)] + ": " + why);
      bgr = cv::Mat::zeros(height_, width_, CV_8UC3);
    }
  }
  if (bgr.cols != width_ || bgr.rows != height_) {
    // In a folder the file is what the user fixes: name it, and the image the size came from.
    const std::string size = std::to_string(bgr.cols) + "x" + std::to_string(bgr.rows);
    const std::string first = std::to_string(width_) + "x" + std::to_string(height_);
    if (!images_.empty())
      throw InputError(images_[size_t(pos_)] + ": the image is " + size + ", expected " + first + " like " +
                       images_[sized_by_] + " (frame " + std::to_string(pos_) + " of " + path_ +
                       "; every image of a folder must have one size)");
    throw InputError(path_ + ": frame " + std::to_string(pos_) + " is " + size + ", the first frame is " + first);
  }
  rgb = to_rgb(bgr);
  ++pos_;
  return true;
}

}  // namespace haptic
