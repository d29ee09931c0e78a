#include "host/detect/hand_tracker.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <tuple>

namespace haptic::detect {

namespace {

bool usable(const NormRect& r) {
  return r.w > 0 && r.h > 0 && std::isfinite(r.cx) && std::isfinite(r.cy) && std::isfinite(r.w) &&
         std::isfinite(r.h) && std::isfinite(r.rot);
}

}  // namespace

Letterbox palm_tensor(const cv::Mat& rgb, float* out) {
  return image_to_tensor(rgb, whole_image_roi(rgb.cols, rgb.rows), kPalmInput, Border::Zero, out);
}

HandTracker::HandTracker(HandModels& models, TrackerOptions opt) : models_(models), opt_(opt) {
  if (opt_.max_hands < 1)
    throw std::invalid_argument("HandTracker: max_hands must be at least 1, got " +
                                std::to_string(opt_.max_hands));
}

FrameHands HandTracker::process(const cv::Mat& rgb, PalmAhead ahead) {
  const int W = rgb.cols, H = rgb.rows;
  FrameHands out;
  std::vector<NormRect> palm_rects;
  std::vector<float> palm_scores;
  if (wants_palm()) {
    std::vector<PalmRaw> raw;
    Letterbox pad = ahead.pad;
    if (!ahead.raw) {
      constexpr size_t kPalmFloats = size_t(kPalmInput) * kPalmInput * 3;
      palm_input_.resize(kPalmFloats);
      pad = palm_tensor(rgb, palm_input_.data());
      raw = models_.palm(palm_input_, 1);
      if (raw.size() != 1)
        throw std::runtime_error("palm model returned " + std::to_string(raw.size()) +
                                 " results for 1 image");
    }
    PalmOptions po;
    po.min_score = opt_.min_detection;
    out.palms = palm_detections(ahead.raw ? *ahead.raw : raw[0], pad, po);
    out.palm_ran = true;
    // ClipDetectionVectorSizeCalculator: the first num_hands, which NMS ordered best first.
    for (size_t i = 0; i < out.palms.size() && static_cast<int>(i) < opt_.max_hands; ++i) {
      palm_rects.push_back(palm_to_rect(out.palms[i], W, H));
      palm_scores.push_back(out.palms[i].score);
    }
  }
  std::vector<TrackedRect> rects = associate_rects(palm_rects, prev_, 0.5f, palm_scores);
  // A degenerate ROI (a palm box of no size, or landmarks a broken backend made NaN) has no
  // crop; MediaPipe would warp garbage from it, we drop it.
  std::erase_if(rects, [](const TrackedRect& r) { return !usable(r.rect); });

  constexpr size_t kCropFloats = size_t(kLandmarkInput) * kLandmarkInput * 3;
  crops_.resize(rects.size() * kCropFloats);
  std::vector<Letterbox> pads;
  for (size_t i = 0; i < rects.size(); ++i)
    pads.push_back(image_to_tensor(rgb, pixel_roi(rects[i].rect, W, H), kLandmarkInput,
                                   Border::Replicate, crops_.data() + i * kCropFloats));
  std::vector<LandmarkRaw> raw;
  if (!rects.empty()) {
    raw = models_.landmarks(crops_, static_cast<int>(rects.size()));
    if (raw.size() != rects.size())
      throw std::runtime_error("landmark model returned " + std::to_string(raw.size()) +
                               " results for " + std::to_string(rects.size()) + " crops");
  }
  for (size_t i = 0; i < rects.size(); ++i) {
    TrackedHand h;
    h.landmarks = project_landmarks(raw[i], rects[i].rect, pads[i]);
    if (!hand_present(h.landmarks.presence, opt_.min_presence)) continue;
    h.track_id = rects[i].track_id;
    h.from_palm = rects[i].track_id < 0;
    h.roi = rects[i].rect;
    h.palm_score = rects[i].palm_score;
    h.next_roi = landmarks_to_rect(h.landmarks.norm, W, H);
    h.box = {INFINITY, INFINITY, -INFINITY, -INFINITY};
    for (int k = 0; k < kLandmarks; ++k) {
      const float x = h.landmarks.norm[3 * k] * W, y = h.landmarks.norm[3 * k + 1] * H;
      h.pixels[2 * k] = x;
      h.pixels[2 * k + 1] = y;
      h.box.x1 = std::min(h.box.x1, x), h.box.y1 = std::min(h.box.y1, y);
      h.box.x2 = std::max(h.box.x2, x), h.box.y2 = std::max(h.box.y2, y);
    }
    out.hands.push_back(h);
  }
  merge_duplicates(out);
  assign_new_ids(out.hands);
  prev_.clear();
  for (const TrackedHand& h : out.hands)
    if (usable(h.next_roi)) prev_.push_back({h.next_roi, h.track_id, h.palm_score});
  ++frame_;
  return out;
}

void HandTracker::merge_duplicates(FrameHands& out) {
  std::vector<TrackedHand>& hands = out.hands;
  if (hands.size() < 2) return;
  auto frames_of = [&](const TrackedHand& h) { return h.track_id >= 0 ? seen_[h.track_id].frames : 0; };
  // Preference: the longer-lived track (a new hand from a palm has 0 frames), then presence,
  // then the association's order.
  std::vector<size_t> order(hands.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) {
    const int fa = frames_of(hands[a]), fb = frames_of(hands[b]);
    if (fa != fb) return fa > fb;
    return hands[a].landmarks.presence > hands[b].landmarks.presence;
  });
  std::vector<bool> keep(hands.size(), false);
  std::vector<size_t> kept;
  for (size_t i : order) {
    bool dup = false;
    for (size_t k : kept) {
      const float iou = box_iou(hands[i].box, hands[k].box);
      if (iou > opt_.merge_iou) {
        out.merged.push_back({hands[k].track_id, hands[i].track_id, iou});
        dup = true;
        break;
      }
    }
    if (!dup) keep[i] = true, kept.push_back(i);
  }
  if (kept.size() == hands.size()) return;
  std::vector<TrackedHand> rest;
  for (size_t i = 0; i < hands.size(); ++i)
    if (keep[i]) rest.push_back(std::move(hands[i]));
  hands = std::move(rest);
}

void HandTracker::assign_new_ids(std::vector<TrackedHand>& hands) {
  // The hands tracked into this frame are seen now; every other known id may be re-found.
  for (const TrackedHand& h : hands)
    if (h.track_id >= 0) seen_[h.track_id] = {h.track_id, frame_, h.box, seen_[h.track_id].frames + 1};
  std::vector<std::tuple<float, size_t, int>> pairs;  // distance, hand, lost id
  for (size_t i = 0; i < hands.size(); ++i) {
    if (hands[i].track_id >= 0) continue;
    const AaBox& b = hands[i].box;
    const float cx = (b.x1 + b.x2) / 2, cy = (b.y1 + b.y2) / 2;
    for (const Seen& s : seen_) {
      if (s.last_frame >= frame_ || frame_ - s.last_frame - 1 > opt_.max_gap) continue;
      const float d = std::hypot(cx - (s.box.x1 + s.box.x2) / 2, cy - (s.box.y1 + s.box.y2) / 2);
      const float reach = opt_.reid_distance * std::max(s.box.x2 - s.box.x1, s.box.y2 - s.box.y1);
      if (d <= reach) pairs.emplace_back(d, i, s.id);
    }
  }
  std::sort(pairs.begin(), pairs.end());
  for (const auto& [d, i, id] : pairs) {
    if (hands[i].track_id >= 0 || seen_[id].last_frame == frame_) continue;
    hands[i].track_id = id;
    seen_[id] = {id, frame_, hands[i].box, seen_[id].frames + 1};
  }
  for (TrackedHand& h : hands)
    if (h.track_id < 0) {
      h.track_id = next_id_++;
      seen_.push_back({h.track_id, frame_, h.box, 1});
    }
}

}  // namespace haptic::detect
