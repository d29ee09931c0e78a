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
  std::map<int, bool> settled;  // id -> left
  for (TrackSide* s : order) {
    auto side_free = [&](bool left) {
      for (int o : overlaps[s->track_id])
        if (auto it = settled.find(o); it != settled.end() && it->second == left) return false;
      return true;
    };
    const bool voted_left = !(s->vote > 0);
    if (side_free(voted_left)) {
      s->left = voted_left;
    } else if (side_free(!voted_left)) {
      s->left = !voted_left;
      s->flipped = true;
    } else {
      s->dropped = true;
      continue;
    }
    settled[s->track_id] = s->left;
  }
  return sides;
}

}  // namespace haptic::detect
