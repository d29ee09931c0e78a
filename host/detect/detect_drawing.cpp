#include "host/detect/detect_drawing.h"

#include "host/outputs/overlay_video.h"
#include "host/outputs/text_fit.h"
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

void draw_detect_frame(cv::Mat& bgr, const FrameHands& hands, const std::map<int, TrackSide>& sides,
                       cv::Size video) {
  if (video.empty()) video = bgr.size();
  // Pixel centres map as cv::resize maps them: x -> (x + 0.5) s - 0.5.
  const float sx = float(bgr.cols) / float(video.width), sy = float(bgr.rows) / float(video.height);
  const auto scaled = [&](float x, float y) { return cv::Point2f((x + 0.5f) * sx - 0.5f, (y + 0.5f) * sy - 0.5f); };
  // Line widths grow with the frame so they stay visible on large videos.
  const int thick = std::max(1, static_cast<int>(std::lround(std::max(bgr.cols, bgr.rows) / 400.0)));
  for (const TrackedHand& h : hands.hands) {
    auto it = sides.find(h.track_id);
    const bool known = it != sides.end();
    const bool left = known && it->second.left;
    const cv::Scalar colour = !known ? cv::Scalar(160, 160, 160)
                              : left ? cv::Scalar(255, 128, 0)   // blue-ish
                                     : cv::Scalar(0, 96, 255);   // orange
    auto pt = [&](int k) { return scaled(h.pixels[2 * k], h.pixels[2 * k + 1]); };
    const cv::Point2f b1 = scaled(h.box.x1, h.box.y1), b2 = scaled(h.box.x2, h.box.y2);
    cv::rectangle(bgr, b1, b2, colour, thick, cv::LINE_AA);
    for (const auto& [a, b] : hand_bones()) cv::line(bgr, pt(a), pt(b), colour, thick, cv::LINE_AA);
    for (int k = 0; k < kLandmarks; ++k)
      cv::circle(bgr, pt(k), thick + 1, cv::Scalar(255, 255, 255), cv::FILLED, cv::LINE_AA);
    const std::string label = "#" + std::to_string(h.track_id) + " " +
                              (!known ? std::string("unsettled") : output_track_id(it->second));
    // Above the box where there is room, else inside the frame's edge (fit_label).
    const TextFit fit = fit_label(label, bgr.size(), {int(b1.x), int(b1.y) - 4}, 0.5 * thick, thick);
    cv::putText(bgr, label, fit.origin, cv::FONT_HERSHEY_SIMPLEX, fit.scale, colour, thick, cv::LINE_AA);
  }
}

int write_detect_video(const std::string& path, const std::function<bool(cv::Mat& rgb)>& next_rgb,
                       const std::vector<FrameHands>& frames, const std::map<int, TrackSide>& sides,
                       double fps, int max_side, const std::function<void(int64_t)>& on_frame) {
  std::optional<Mp4Writer> writer;
  cv::Mat rgb, small, bgr;
  cv::Size out_size;
  size_t t = 0;
  while (next_rgb(rgb)) {
    if (t >= frames.size())
      throw InputError(path + ": the video has more frames than were tracked (" +
                       std::to_string(frames.size()) + ")");
    if (!writer) {
      out_size = overlay_size(rgb.cols, rgb.rows, max_side);
      writer.emplace(path, out_size, fps);
    }
    // Scaled before the colour conversion and the drawing, so a 4K clip costs what 1280 px does.
    const cv::Mat* src = &rgb;
    if (out_size != rgb.size()) cv::resize(rgb, small, out_size, 0, 0, cv::INTER_AREA), src = &small;
    cv::cvtColor(*src, bgr, cv::COLOR_RGB2BGR);
    draw_detect_frame(bgr, frames[t], sides, rgb.size());
    writer->write(bgr);
    ++t;
    if (on_frame) on_frame(int64_t(t));
  }
  if (!writer) throw InputError(path + ": the video gave no frames");
  if (t != frames.size())
    throw InputError(path + ": the video gave " + std::to_string(t) + " frames, " +
                     std::to_string(frames.size()) + " were tracked");
  writer->finish();
  return static_cast<int>(t);
}

}  // namespace haptic::detect
