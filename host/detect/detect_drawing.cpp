#include "host/detect/detect_drawing.h"

#include "host/outputs/video_file.h"
#include "model/io/array.h"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <optional>

namespace haptic::detect {

const std::vector<std::pair<int, int>>& hand_bones() {
  static const std::vector<std::pair<int, int>> bones = [] {
    std::vector<std::pair<int, int>> b;
    for (int finger = 0; finger < 5; ++finger) {
      int prev = 0;
      for (int j = 1; j <= 4; ++j) {
        const int cur = 4 * finger + j;
        b.emplace_back(prev, cur);
        prev = cur;
      }
    }
    return b;
  }();
  return bones;
}

void draw_detect_frame(cv::Mat& bgr, const FrameHands& hands, const std::map<int, TrackSide>& sides) {
  // Line widths grow with the frame so they stay visible on large videos.
  const int thick = std::max(1, static_cast<int>(std::lround(std::max(bgr.cols, bgr.rows) / 400.0)));
  const double font = 0.5 * thick;
  for (const TrackedHand& h : hands.hands) {
    auto it = sides.find(h.track_id);
    const bool known = it != sides.end() && !it->second.dropped;
    const bool left = known && it->second.left;
    const cv::Scalar colour = !known ? cv::Scalar(160, 160, 160)
                              : left ? cv::Scalar(255, 128, 0)   // blue-ish
                                     : cv::Scalar(0, 96, 255);   // orange
    auto pt = [&](int k) { return cv::Point2f(h.pixels[2 * k], h.pixels[2 * k + 1]); };
    cv::rectangle(bgr, cv::Point2f(h.box.x1, h.box.y1), cv::Point2f(h.box.x2, h.box.y2), colour,
                  thick, cv::LINE_AA);
    for (const auto& [a, b] : hand_bones()) cv::line(bgr, pt(a), pt(b), colour, thick, cv::LINE_AA);
    for (int k = 0; k < kLandmarks; ++k)
      cv::circle(bgr, pt(k), thick + 1, cv::Scalar(255, 255, 255), cv::FILLED, cv::LINE_AA);
    const std::string label = "#" + std::to_string(h.track_id) + " " +
                              (!known ? std::string("dropped") : left ? "left" : "right");
    const cv::Point org(static_cast<int>(h.box.x1), static_cast<int>(std::max(12.f, h.box.y1 - 4)));
    cv::putText(bgr, label, org, cv::FONT_HERSHEY_SIMPLEX, font, colour, thick, cv::LINE_AA);
  }
}

int write_detect_video(const std::string& path, const std::function<bool(cv::Mat& rgb)>& next_rgb,
                       const std::vector<FrameHands>& frames, const std::map<int, TrackSide>& sides,
                       double fps) {
  std::optional<Mp4Writer> writer;
  cv::Mat rgb, bgr;
  size_t t = 0;
  while (next_rgb(rgb)) {
    if (t >= frames.size())
      throw InputError(path + ": the video has more frames than were tracked (" +
                       std::to_string(frames.size()) + ")");
    cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
    if (!writer) writer.emplace(path, bgr.size(), fps);
    draw_detect_frame(bgr, frames[t], sides);
    writer->write(bgr);
    ++t;
  }
  if (!writer) throw InputError(path + ": the video gave no frames");
  if (t != frames.size())
    throw InputError(path + ": the video gave " + std::to_string(t) + " frames, " +
                     std::to_string(frames.size()) + " were tracked");
  writer->finish();
  return static_cast<int>(t);
}

}  // namespace haptic::detect
