#include "host/detect/palm_detections.h"

#include "host/detect/palm_anchors.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <numeric>
#include <stdexcept>
#include <string>

namespace haptic::detect {

std::vector<PalmDetection> decode_palms(const PalmRaw& raw, const PalmOptions& opt) {
  if (raw.regressors.size() != size_t(kPalmAnchors) * kPalmCoords || raw.logits.size() != size_t(kPalmAnchors))
    throw std::invalid_argument("decode_palms: expected 2016x18 regressors and 2016 logits, got " +
                                std::to_string(raw.regressors.size()) + " and " +
                                std::to_string(raw.logits.size()));
  const auto& anchors = palm_anchors();
  constexpr float kScale = 192.f;  // x_scale = y_scale = w_scale = h_scale
  std::vector<PalmDetection> out;
  for (int i = 0; i < kPalmAnchors; ++i) {
    float logit = raw.logits[i];
    logit = logit < -opt.score_clip ? -opt.score_clip : logit;
    logit = logit > opt.score_clip ? opt.score_clip : logit;
    const float score = 1.f / (1.f + std::exp(-logit));
    if (!(score >= opt.min_score)) continue;  // a NaN logit never passes, as in MediaPipe
    const float* r = &raw.regressors[size_t(i) * kPalmCoords];
    const Anchor& a = anchors[i];
    // reverse_output_order: x, y, w, h; anchors have width = height = 1.
    const float xc = r[0] / kScale + a.x, yc = r[1] / kScale + a.y;
    const float w = r[2] / kScale, h = r[3] / kScale;
    const float xmin = xc - w / 2.f, ymin = yc - h / 2.f, xmax = xc + w / 2.f, ymax = yc + h / 2.f;
    PalmDetection d;
    d.xmin = xmin;
    d.ymin = ymin;
    d.width = xmax - xmin;
    d.height = ymax - ymin;
    // Negative sizes come from the model's raw predictions; downstream code assumes none.
    if (d.width < 0 || d.height < 0 || std::isnan(d.width) || std::isnan(d.height)) continue;
    for (int k = 0; k < kPalmKeypoints; ++k) {
      d.keypoints[2 * k] = r[4 + 2 * k] / kScale + a.x;
      d.keypoints[2 * k + 1] = r[4 + 2 * k + 1] / kScale + a.y;
    }
    d.score = score;
    out.push_back(d);
  }
  return out;
}

std::vector<PalmDetection> weighted_nms(const std::vector<PalmDetection>& dets, float iou) {
  std::vector<int> remaining(dets.size());
  std::iota(remaining.begin(), remaining.end(), 0);
  std::stable_sort(remaining.begin(), remaining.end(),
                   [&](int a, int b) { return dets[a].score > dets[b].score; });
  std::vector<PalmDetection> out;
  std::vector<int> candidates, rest;
  while (!remaining.empty()) {
    const size_t before = remaining.size();
    const PalmDetection& top = dets[remaining[0]];
    const AaBox top_box = top.box();
    candidates.clear();
    rest.clear();
    for (int i : remaining) (box_iou(dets[i].box(), top_box) > iou ? candidates : rest).push_back(i);
    PalmDetection merged = top;
    if (!candidates.empty()) {
      float total = 0, x1 = 0, y1 = 0, x2 = 0, y2 = 0;
      std::array<float, 2 * kPalmKeypoints> kp{};
      for (int i : candidates) {
        const PalmDetection& c = dets[i];
        total += c.score;
        x1 += c.xmin * c.score;
        y1 += c.ymin * c.score;
        x2 += (c.xmin + c.width) * c.score;
        y2 += (c.ymin + c.height) * c.score;
        for (int k = 0; k < 2 * kPalmKeypoints; ++k) kp[k] += c.keypoints[k] * c.score;
      }
      merged.xmin = x1 / total;
      merged.ymin = y1 / total;
      merged.width = x2 / total - merged.xmin;
      merged.height = y2 / total - merged.ymin;
      for (int k = 0; k < 2 * kPalmKeypoints; ++k) merged.keypoints[k] = kp[k] / total;
    }
    out.push_back(merged);
    remaining.swap(rest);
    // A top box with no area overlaps nothing, not even itself: MediaPipe stops there.
    if (remaining.size() == before) break;
  }
  return out;
}

void remove_letterbox(std::vector<PalmDetection>& dets, const Letterbox& pad) {
  const float lr = pad.l + pad.r, tb = pad.t + pad.b;
  for (PalmDetection& d : dets) {
    d.xmin = (d.xmin - pad.l) / (1.f - lr);
    d.ymin = (d.ymin - pad.t) / (1.f - tb);
    d.width = d.width / (1.f - lr);
    d.height = d.height / (1.f - tb);
    for (int k = 0; k < kPalmKeypoints; ++k) {
      d.keypoints[2 * k] = (d.keypoints[2 * k] - pad.l) / (1.f - lr);
      d.keypoints[2 * k + 1] = (d.keypoints[2 * k + 1] - pad.t) / (1.f - tb);
    }
  }
}

NormRect palm_to_rect(const PalmDetection& d, int width, int height) {
  NormRect r{d.xmin + d.width / 2, d.ymin + d.height / 2, d.width, d.height, 0.f};
  // rotation_vector_start_keypoint_index 0 (wrist centre), end 2 (middle-finger MCP),
  // target angle 90 degrees, measured in pixels.
  const float W = float(width), H = float(height);
  const float x0 = d.keypoints[0] * W, y0 = d.keypoints[1] * H;
  const float x1 = d.keypoints[4] * W, y1 = d.keypoints[5] * H;
  const float target = static_cast<float>(std::numbers::pi * 90.f / 180.f);
  r.rot = normalize_radians(target - std::atan2(-(y1 - y0), x1 - x0));
  return transform_rect(r, width, height, 2.6f, -0.5f);
}

std::vector<PalmDetection> palm_detections(const PalmRaw& raw, const Letterbox& pad,
                                           const PalmOptions& opt) {
  std::vector<PalmDetection> dets = weighted_nms(decode_palms(raw, opt), opt.nms_iou);
  remove_letterbox(dets, pad);
  return dets;
}

}  // namespace haptic::detect
