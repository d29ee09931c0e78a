#include "host/detect/hand_landmarks.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

namespace haptic::detect {

HandLandmarks project_landmarks(const LandmarkRaw& raw, const NormRect& roi, const Letterbox& pad) {
  HandLandmarks out;
  out.presence = raw.presence;
  out.handedness = raw.handedness;
  const float S = float(kLandmarkInput), normalize_z = 0.4f;
  const float lr = pad.l + pad.r, tb = pad.t + pad.b;
  const float c = std::cos(roi.rot), s = std::sin(roi.rot);
  for (int i = 0; i < kLandmarks; ++i) {
    // TensorsToLandmarks: normalised to the tensor, z scaled as x and by normalize_z.
    float x = raw.xyz[3 * i] / S, y = raw.xyz[3 * i + 1] / S, z = raw.xyz[3 * i + 2] / S / normalize_z;
    // Letterbox removal (z scales as x).
    x = (x - pad.l) / (1.f - lr);
    y = (y - pad.t) / (1.f - tb);
    z = z / (1.f - lr);
    // Projection from the ROI into the image.
    const float px = x - 0.5f, py = y - 0.5f;
    out.norm[3 * i] = (c * px - s * py) * roi.w + roi.cx;
    out.norm[3 * i + 1] = (s * px + c * py) * roi.h + roi.cy;
    out.norm[3 * i + 2] = z * roi.w;
    const float wx = raw.world[3 * i], wy = raw.world[3 * i + 1];
    out.world[3 * i] = c * wx - s * wy;
    out.world[3 * i + 1] = s * wx + c * wy;
    out.world[3 * i + 2] = raw.world[3 * i + 2];
  }
  return out;
}

NormRect landmarks_to_rect(const std::array<float, 3 * kLandmarks>& norm, int width, int height) {
  // hand_landmark_landmarks_to_roi.pbtxt keeps the palm and the lower finger joints only.
  constexpr int kSubset[] = {0, 1, 2, 3, 5, 6, 9, 10, 13, 14, 17, 18};
  constexpr int kN = sizeof(kSubset) / sizeof(kSubset[0]);
  float x[kN], y[kN];
  for (int i = 0; i < kN; ++i) x[i] = norm[3 * kSubset[i]], y[i] = norm[3 * kSubset[i] + 1];
  const float W = float(width), H = float(height);
  // Rotation: from the wrist (subset 0) to the mean of the index and ring MCPs (subset 4, 8)
  // averaged with the middle MCP (subset 6), turned to point up.
  const float x0 = x[0] * W, y0 = y[0] * H;
  const float x1 = ((x[4] + x[8]) / 2.f + x[6]) / 2.f * W;
  const float y1 = ((y[4] + y[8]) / 2.f + y[6]) / 2.f * H;
  const float target = static_cast<float>(std::numbers::pi * 0.5f);
  const float rot = normalize_radians(target - std::atan2(-(y1 - y0), x1 - x0));
  const float rev = normalize_radians(-rot);

  // MediaPipe starts its maxima at numeric_limits<float>::min() (the smallest positive float,
  // not the lowest); kept, since it only matters when every value is negative.
  float max_x = std::numeric_limits<float>::min(), max_y = std::numeric_limits<float>::min();
  float min_x = std::numeric_limits<float>::max(), min_y = std::numeric_limits<float>::max();
  for (int i = 0; i < kN; ++i) {
    max_x = std::max(max_x, x[i]), max_y = std::max(max_y, y[i]);
    min_x = std::min(min_x, x[i]), min_y = std::min(min_y, y[i]);
  }
  const float acx = (max_x + min_x) / 2.f, acy = (max_y + min_y) / 2.f;
  max_x = max_y = std::numeric_limits<float>::min();
  min_x = min_y = std::numeric_limits<float>::max();
  const float cr = std::cos(rev), sr = std::sin(rev);
  for (int i = 0; i < kN; ++i) {
    const float ox = (x[i] - acx) * W, oy = (y[i] - acy) * H;
    const float px = ox * cr - oy * sr, py = ox * sr + oy * cr;
    max_x = std::max(max_x, px), max_y = std::max(max_y, py);
    min_x = std::min(min_x, px), min_y = std::min(min_y, py);
  }
  const float pcx = (max_x + min_x) / 2.f, pcy = (max_y + min_y) / 2.f;
  const float c = std::cos(rot), s = std::sin(rot);
  const float cx = pcx * c - pcy * s + W * acx;
  const float cy = pcx * s + pcy * c + H * acy;
  const NormRect r{cx / W, cy / H, (max_x - min_x) / W, (max_y - min_y) / H, rot};
  return transform_rect(r, width, height, 2.0f, -0.1f);
}

}  // namespace haptic::detect
