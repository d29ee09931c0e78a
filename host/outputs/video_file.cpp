#include "host/outputs/video_file.h"

#include "model/io/array.h"
#include "model/io/atomic_file.h"

#include <atomic>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <system_error>

#include <fcntl.h>
#include <unistd.h>

namespace haptic {

namespace {

std::string temp_video_name(const std::string& path) {
  static std::atomic<unsigned> counter{0};
  const std::filesystem::path p(path);
  // Hidden, and ending in .mp4 so that OpenCV picks the container.
  std::string name = ".";
  name += p.stem().string();
  name += ".tmp." + std::to_string(::getpid()) + "." + std::to_string(counter++) + ".mp4";
  return (p.parent_path() / name).string();
}

void fsync_file(const std::string& file, const std::string& path) {
  int fd = ::open(file.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) throw InputError(path + ": the video writer left no file (" + std::strerror(errno) + ")");
  int synced = ::fsync(fd), e = errno;
  ::close(fd);
  if (synced != 0) throw InputError(path + ": cannot flush the video (" + std::strerror(e) + ")");
}

}  // namespace

Mp4Writer::Mp4Writer(const std::string& path, cv::Size frame_size, double fps)
    : path_(path), tmp_(temp_video_name(path)), size_(frame_size) {
  if (frame_size.width < 2 || frame_size.height < 2)
    throw InputError(path + ": video size " + std::to_string(frame_size.width) + "x" +
                     std::to_string(frame_size.height) + ", expected at least 2x2");
  if (!(fps > 0)) throw InputError(path + ": frame rate " + std::to_string(fps) + ", expected > 0");
  out_size_ = {frame_size.width & ~1, frame_size.height & ~1};
  register_temporary(tmp_);
  for (const char* cc : {"avc1", "mp4v"}) {
    if (writer_.open(tmp_, cv::CAP_FFMPEG, cv::VideoWriter::fourcc(cc[0], cc[1], cc[2], cc[3]), fps,
                     out_size_, true)) {
      codec_ = cc;
      return;
    }
    std::error_code ignored;
    std::filesystem::remove(tmp_, ignored);
  }
  unregister_temporary(tmp_);
  throw InputError(path + ": cannot open an mp4 video writer (H.264 or MPEG-4) for " + tmp_ +
                   " (does the folder exist and is it writable?)");
}

Mp4Writer::~Mp4Writer() {
  if (done_) return;
  writer_.release();
  std::error_code ignored;
  std::filesystem::remove(tmp_, ignored);
  unregister_temporary(tmp_);
}

void Mp4Writer::write(const cv::Mat& bgr) {
  if (bgr.type() != CV_8UC3 || bgr.size() != size_)
    throw InputError(path_ + ": frame " + std::to_string(frames_) + " is " +
                     std::to_string(bgr.cols) + "x" + std::to_string(bgr.rows) + " of type " +
                     std::to_string(bgr.type()) + ", expected " + std::to_string(size_.width) +
                     "x" + std::to_string(size_.height) + " BGR (CV_8UC3)");
  if (out_size_ == size_)
    writer_.write(bgr);
  else
    writer_.write(bgr(cv::Rect(0, 0, out_size_.width, out_size_.height)));
  ++frames_;
}

void Mp4Writer::finish() {
  if (done_) return;
  if (frames_ == 0) throw InputError(path_ + ": no frames to write");
  writer_.release();
  fsync_file(tmp_, path_);
  std::error_code ec;
  std::filesystem::rename(tmp_, path_, ec);
  if (ec)
    throw InputError(path_ + ": cannot rename the finished temporary video into place (" +
                     ec.message() + ")");
  unregister_temporary(tmp_);
  done_ = true;
}

}  // namespace haptic
