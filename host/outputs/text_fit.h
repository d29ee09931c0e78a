#pragma once
// Labels drawn on video frames (overlay.mp4's note, detect.mp4's track ids) that fit the frame:
// a font scaled down until the text is no wider than the frame less its margins, and an origin
// moved inside the frame, so a narrow (portrait) video shows the whole label.
#include <opencv2/core.hpp>

#include <string>

namespace haptic {

struct TextFit {
  double scale = 1;   // the font scale to draw with (cv::FONT_HERSHEY_SIMPLEX)
  cv::Point origin;   // the text's bottom-left, as cv::putText takes it
};

// `text` at `wanted` (its bottom-left) in `scale` and `thickness`, on a frame of `frame`:
// the scale shrunk (not below a readable 0.3) to fit the frame's width less a margin, and the
// origin clamped so the text's box lies inside the frame.
TextFit fit_label(const std::string& text, cv::Size frame, cv::Point wanted, double scale, int thickness);

}  // namespace haptic
