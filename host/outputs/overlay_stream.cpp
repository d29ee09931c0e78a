#include "host/outputs/overlay_stream.h"

#include "host/outputs/rasterizer.h"
#include "host/outputs/video_file.h"
#include "model/io/array.h"

#include <opencv2/imgproc.hpp>

namespace haptic {

namespace {
// Full-size frames waiting to be scaled: at 4K each is 25 MB, so the decoder waits for the
// worker beyond this many (the network is the slower stage; the decoder is rarely held).
constexpr size_t kMaxIncoming = 4;
}  // namespace

OverlayStream::OverlayStream(const std::string& path, int W, int H, int64_t frames, double fps,
                             int max_side, std::vector<OverlayTrack> tracks)
    : path_(path), video_size_(W, H), out_size_(overlay_size(W, H, max_side)), frames_(frames),
      tracks_(std::move(tracks)) {
  writer_ = std::make_unique<Mp4Writer>(path, out_size_, fps);
  worker_ = std::thread([this] { work(); });
}

OverlayStream::~OverlayStream() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    abandon_ = true;
    closing_ = true;
  }
  cv_work_.notify_all();
  cv_space_.notify_all();
  if (worker_.joinable()) worker_.join();
  writer_.reset();  // unfinished: removes the temporary
}

void OverlayStream::fail_if_broken() {
  if (error_) std::rethrow_exception(error_);
}

void OverlayStream::add_frame(int64_t f, const cv::Mat& rgb) {
  std::unique_lock<std::mutex> lock(mu_);
  cv_space_.wait(lock, [&] { return incoming_.size() < kMaxIncoming || error_ || closing_; });
  fail_if_broken();
  incoming_.emplace_back(f, rgb);
  cv_work_.notify_one();
}

void OverlayStream::add_result(int64_t f, std::vector<std::vector<float>> vertices,
                               std::vector<uint8_t> interpolated) {
  std::lock_guard<std::mutex> lock(mu_);
  fail_if_broken();
  results_[f] = Result{std::move(vertices), std::move(interpolated)};
  cv_work_.notify_one();
}

void OverlayStream::work() {
  Rasterizer raster(out_size_.width, out_size_.height);
  int64_t next = 0;
  try {
    for (;;) {
      std::unique_lock<std::mutex> lock(mu_);
      cv_work_.wait(lock, [&] {
        return abandon_ || closing_ || next >= frames_ || !incoming_.empty() ||
               (small_.count(next) && results_.count(next));
      });
      if (abandon_ || next >= frames_) {
        stopped_ = true;
        return;
      }
      if (!incoming_.empty()) {
        auto [f, rgb] = std::move(incoming_.front());
        incoming_.pop_front();
        cv_space_.notify_one();
        lock.unlock();
        cv::Mat bgr;
        if (out_size_ == video_size_) {
          cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
        } else {
          cv::Mat scaled;
          cv::resize(rgb, scaled, out_size_, 0, 0, cv::INTER_AREA);
          cv::cvtColor(scaled, bgr, cv::COLOR_RGB2BGR);
        }
        lock.lock();
        small_[f] = std::move(bgr);
        continue;
      }
      if (!(small_.count(next) && results_.count(next))) {
        if (closing_) throw std::logic_error(path_ + ": frame " + std::to_string(next) + " was never given");
        continue;
      }
      cv::Mat frame = std::move(small_[next]);
      Result res = std::move(results_[next]);
      small_.erase(next);
      results_.erase(next);
      lock.unlock();
      std::vector<OverlayHand> hands;
      for (size_t i = 0; i < tracks_.size() && i < res.vertices.size(); ++i) {
        if (res.vertices[i].empty()) continue;
        OverlayHand h;
        h.vertices = res.vertices[i].data();
        h.V = tracks_[i].V;
        h.faces = &tracks_[i].faces;
        h.intr = tracks_[i].intr;
        h.color_index = int(i);
        h.interpolated = i < res.interpolated.size() && res.interpolated[i];
        hands.push_back(h);
      }
      draw_hands(raster, frame, hands, video_size_);
      writer_->write(frame);
      ++next;
      written_.store(next);
    }
  } catch (...) {
    std::lock_guard<std::mutex> lock(mu_);
    error_ = std::current_exception();
    stopped_ = true;
    cv_space_.notify_all();
  }
}

void OverlayStream::finish() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    closing_ = true;
  }
  cv_work_.notify_all();
  if (worker_.joinable()) worker_.join();
  fail_if_broken();
  if (written_.load() != frames_)
    throw InputError(path_ + ": " + std::to_string(written_.load()) + " of " + std::to_string(frames_) +
                     " frames drawn");
  writer_->finish();
}

}  // namespace haptic
