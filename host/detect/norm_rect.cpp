#include "host/detect/norm_rect.h"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace haptic::detect {

float normalize_radians(float a) {
  // MediaPipe writes this with M_PI, a double, so the expression is evaluated in double.
  const double pi = std::numbers::pi;
  return static_cast<float>(a - 2 * pi * std::floor((a - (-pi)) / (2 * pi)));
}

NormRect transform_rect(const NormRect& r, int image_w, int image_h, float scale, float shift_y) {
  const float W = static_cast<float>(image_w), H = static_cast<float>(image_h);
  NormRect out = r;
  if (r.rot == 0.f) {
    out.cy = r.cy + r.h * shift_y;
  } else {
    // The shift is along the rectangle's rotated y axis, computed in pixels (shift_x = 0).
    const float x_shift = (-H * r.h * shift_y * std::sin(r.rot)) / W;
    const float y_shift = (H * r.h * shift_y * std::cos(r.rot)) / H;
    out.cx = r.cx + x_shift;
    out.cy = r.cy + y_shift;
  }
  const float long_side = std::max(r.w * W, r.h * H);
  out.w = long_side / W * scale;
  out.h = long_side / H * scale;
  return out;
}

float box_iou(const AaBox& a, const AaBox& b) {
  const bool empty = a.x1 > a.x2 || a.y1 > a.y2 || b.x1 > b.x2 || b.y1 > b.y2;
  if (empty || b.x2 < a.x1 || a.x2 < b.x1 || b.y2 < a.y1 || a.y2 < b.y1) return 0.f;
  const float iw = std::min(a.x2, b.x2) - std::max(a.x1, b.x1);
  const float ih = std::min(a.y2, b.y2) - std::max(a.y1, b.y1);
  const float inter = iw * ih;
  const float uni = (a.x2 - a.x1) * (a.y2 - a.y1) + (b.x2 - b.x1) * (b.y2 - b.y1) - inter;
  return uni > 0.f ? inter / uni : 0.f;
}

AaBox unrotated_box(const NormRect& r) {
  const float x1 = r.cx - r.w / 2, y1 = r.cy - r.h / 2;
  return {x1, y1, x1 + r.w, y1 + r.h};
}

}  // namespace haptic::detect
