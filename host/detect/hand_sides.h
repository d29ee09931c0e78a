#pragma once
// Which hand (left or right) each track of a tracked video is, decided over the whole video
// (not MediaPipe's: it labels every frame on its own).
//  - A track's vote is the sum over its frames of (handedness - 0.5): a confidence-weighted
//    majority, so a few uncertain or flipped frames do not change the side. Right when > 0 (the
//    un-mirrored convention, DETECTOR.md §6).
//  - One hand per side per frame: tracks are settled in order of decreasing |vote| (the more
//    confident first; equal votes by id). A track takes its voted side unless a track already
//    settled on that side shares a frame with it; then it takes the other side, again unless
//    an overlapping track holds it; then (a third hand at once, only with max_hands > 2) it
//    keeps its voted side in a further output track of that side: the first of them with no
//    overlapping track (lane 1, 2, ...), so every track found is written.
//  - Output track ids (output_track_id): "right" and "left" for lane 0, as the official demo's;
//    "right_1", "left_1", "right_2", ... for the further lanes.
#include "host/detect/hand_tracker.h"

#include <map>
#include <string>
#include <vector>

namespace haptic::detect {

struct TrackSide {
  int track_id = -1;
  double vote = 0;     // sum of (handedness - 0.5)
  int frames = 0;      // frames the track has a hand in
  bool left = false;
  int lane = 0;          // which output track of its side (0: "right"/"left")
  bool flipped = false;  // got the side opposite its vote (lost a conflict)
};

std::map<int, TrackSide> assign_sides(const std::vector<FrameHands>& frames);

// "right", "left", "right_1", "left_1", ...: the output track a tracker's track is written to.
std::string output_track_id(bool left, int lane);
inline std::string output_track_id(const TrackSide& s) { return output_track_id(s.left, s.lane); }

}  // namespace haptic::detect
