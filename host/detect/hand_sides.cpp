#include "host/detect/hand_sides.h"

#include <algorithm>
#include <cmath>
#include <set>

namespace haptic::detect {

double side_weight(double handedness, double presence, double palm_score) {
  const double c = std::clamp(std::fabs(2 * handedness - 1), 0.0, 1.0);
  const double p = std::clamp(presence, 0.0, 1.0);
  const double palm = palm_score > 0 ? std::min(palm_score, 1.0) : 1.0;
  return std::isfinite(c) ? c * p * palm : 0.0;
}

double side_weight(const TrackedHand& h) {
  return side_weight(h.landmarks.handedness, h.landmarks.presence, h.palm_score);
}

void SideVote::add(double handedness, double weight) {
  const int frame = frames_++;
  if (!(weight > 0) || handedness == 0.5) return;  // says nothing (or NaN)
  const bool says_left = handedness < 0.5;
  vote_ += says_left ? -weight : weight;
  (says_left ? left_w_ : right_w_) += weight;
  if (!decided_) {
    if (std::fabs(vote_) >= kSideDecide) {
      decided_ = true;
      left_ = vote_ < 0;
      decided_at_ = frame;
    }
    return;
  }
  if (says_left == left_) {
    against_ = std::max(0.0, against_ - weight);
  } else if (std::fabs(2 * handedness - 1) >= kSideStrong) {
    against_ += weight;
    if (against_ >= kSideRevise) {
      left_ = !left_;
      ++revisions_;
      against_ = 0;
    }
  }
}

bool SideVote::left() const { return decided_ ? left_ : !(vote_ > 0); }

double SideVote::strength() const { return left() ? left_w_ - right_w_ : right_w_ - left_w_; }

std::map<int, TrackSide> assign_sides(const std::vector<FrameHands>& frames) {
  std::map<int, TrackSide> sides;
  std::map<int, SideVote> votes;
  std::map<int, std::set<int>> overlaps;  // id -> ids sharing a frame with it
  for (const FrameHands& f : frames) {
    for (const TrackedHand& h : f.hands) {
      votes[h.track_id].add(h.landmarks.handedness, side_weight(h));
      for (const TrackedHand& o : f.hands)
        if (o.track_id != h.track_id) overlaps[h.track_id].insert(o.track_id);
    }
  }
  std::vector<std::pair<double, TrackSide*>> order;  // strength, track
  for (const auto& [id, v] : votes) {
    TrackSide& s = sides[id];
    s.track_id = id;
    s.vote = v.vote();
    s.frames = v.frames();
    s.left = v.left();
    s.decided_at = v.decided_at();
    s.revisions = v.revisions();
    order.emplace_back(v.strength(), &s);
  }
  std::stable_sort(order.begin(), order.end(), [](const auto& a, const auto& b) { return a.first > b.first; });
  std::map<int, std::pair<bool, int>> settled;  // id -> (left, lane)
  for (auto& [strength, s] : order) {
    auto free = [&](bool left, int lane) {
      for (int o : overlaps[s->track_id])
        if (auto it = settled.find(o); it != settled.end() && it->second == std::make_pair(left, lane)) return false;
      return true;
    };
    const bool decided_left = s->left;
    if (free(decided_left, 0)) {
    } else if (free(!decided_left, 0)) {
      s->left = !decided_left;
      s->flipped = true;
    } else {
      // A further hand at once: a further output track of its decided side.
      s->lane = 1;
      while (!free(decided_left, s->lane)) ++s->lane;
    }
    settled[s->track_id] = {s->left, s->lane};
  }
  return sides;
}

std::string output_track_id(bool left, int lane) {
  const std::string side = left ? "left" : "right";
  return lane == 0 ? side : side + "_" + std::to_string(lane);
}

}  // namespace haptic::detect
