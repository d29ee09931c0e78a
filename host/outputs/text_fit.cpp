#include "host/outputs/text_fit.h"

#include <opencv2/imgproc.hpp>

#include <algorithm>

namespace haptic {

TextFit fit_label(const std::string& text, cv::Size frame, cv::Point wanted, double scale, int thickness) {
  constexpr int kFont = cv::FONT_HERSHEY_SIMPLEX;
  const int margin = std::max(4, frame.width / 100);
  const int room = std::max(1, frame.width - 2 * margin);
  int base = 0;
  cv::Size box = cv::getTextSize(text, kFont, scale, thickness, &base);
  if (box.width > room) {
    // Text width is close to linear in the scale; one correction, then a check.
    scale = std::max(0.3, scale * double(room) / double(box.width));
    box = cv::getTextSize(text, kFont, scale, thickness, &base);
    while (box.width > room && scale > 0.3) {
      scale = std::max(0.3, scale * 0.9);
      box = cv::getTextSize(text, kFont, scale, thickness, &base);
    }
  }
  TextFit f;
  f.scale = scale;
  // The outline drawn around a label (thickness) reaches beyond the measured box by about that much.
  const int pad = thickness + 1;
  f.origin.x = std::clamp(wanted.x, margin, std::max(margin, frame.width - margin - box.width - pad));
  f.origin.y = std::clamp(wanted.y, box.height + pad, std::max(box.height + pad, frame.height - base - pad));
  return f;
}

}  // namespace haptic
