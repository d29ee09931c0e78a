#include "host/detect/hand_sides.h"

#include <algorithm>
#include <cmath>
#include <set>

namespace haptic::detect {

std::map<int, TrackSide> assign_sides(const std::vector<FrameHands>& frames) {
  std::map<int, TrackSide> sides;
  std::map<int, std::set<int>> overlaps;  // id -> ids sharing a frame with it
  for (const FrameHands& f : frames) {
    for (const TrackedHand& h : f.hands) {
      TrackSide& s = sides[h.track_id];
      s.track_id = h.track_id;
      s.vote += double(h.landmarks.handedness) - 0.5;
      ++s.frames;
      for (const TrackedHand& o : f.hands)
        if (o.track_id != h.track_id) overlaps[h.track_id].insert(o.track_id);
    }
  }
  std::vector<TrackSide*> order;
  for (auto& [id, s] : sides) order.push_back(&s);
  std::stable_sort(order.begin(), order.end(), [](const TrackSide* a, const TrackSide* b) {
    return std::fabs(a->vote) > std::fabs(b->vote);
  });
  std::map<int, std::pair<bool, int>> settled;  // id -> (left, lane)
  for (TrackSide* s : order) {
    auto free = [&](bool left, int lane) {
      for (int o : overlaps[s->track_id])
        if (auto it = settled.find(o); it != settled.end() && it->second == std::make_pair(left, lane)) return false;
      return true;
    };
    const bool voted_left = !(s->vote > 0);
    s->left = voted_left;
    if (free(voted_left, 0)) {
    } else if (free(!voted_left, 0)) {
      s->left = !voted_left;
      s->flipped = true;
    } else {
      // A further hand at once: a further output track of its voted side.
      s->lane = 1;
      while (!free(voted_left, s->lane)) ++s->lane;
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
