#pragma once
// Which hand (left or right) each track of a tracked video is (not MediaPipe's: it labels every
// frame on its own).
//
// Evidence per frame (side_weight): the landmark model's handedness h is right when > 0.5 (the
// un-mirrored convention, DETECTOR.md §6); how sure it is, c = |2h - 1| (0 at 0.5, 1 at 0 or 1),
// is weighed by how sure the hand is there at all: the presence score and the palm detector's
// score for the hand (TrackedHand::palm_score; 1 where none is known). w = c * presence * palm,
// in [0, 1]; the frame says right with weight w when h > 0.5, left when h < 0.5.
//
// Per track, in frame order (SideVote, causal, so an online caller can use it as frames come):
//  - decided early: the side as soon as the summed signed weight reaches kDecide (1.5: two
//    frames at h 0.95 with presence and palm 0.9 (w 0.77 each), four at h 0.76); a track that
//    never gets there takes the sign of its sum at its end (right when > 0).
//  - revised only on strong evidence: once decided, a CUSUM of the evidence against the side,
//    r = max(0, r + w) on a strong contrary frame (c >= kStrong = 0.6: h <= 0.2 or >= 0.8),
//    r = max(0, r - w) on a frame for the side; weak contrary frames (0.2 < h < 0.8) count
//    for nothing. The side flips when r reaches kRevise (6: about eight frames at w 0.77 more
//    than those for the side, a quarter of a second at 30 fps; four times what deciding took).
//    A transient flip (a few frames of occlusion or motion blur) never gets there; a first
//    decision that was wrong (blurred first frames), contradicted for the rest of the track,
//    does. Then r starts again from 0.
//  A track's side is the last one decided: a track is one hand, so it is its side in every frame.
//  - One hand per side per frame: tracks are settled in order of decreasing strength (the
//    weight of the evidence for the side decided less that against it; equal by id). A track
//    takes its decided side unless a track already settled on that side shares a frame with it;
//    then it takes the other side, again unless an overlapping track holds it; then (a third
//    hand at once, only with max_hands > 2) it keeps its decided side in a further output track
//    of that side: the first of them with no overlapping track (lane 1, 2, ...), so every track
//    found is written.
//  - Output track ids (output_track_id): "right" and "left" for lane 0, as the official demo's;
//    "right_1", "left_1", "right_2", ... for the further lanes.
#include "host/detect/hand_tracker.h"

#include <map>
#include <string>
#include <vector>

namespace haptic::detect {

// The rule's thresholds (see above).
inline constexpr double kSideDecide = 1.5;
inline constexpr double kSideStrong = 0.6;
inline constexpr double kSideRevise = 6.0;

// A frame's evidence weight w (see above); palm_score <= 0 counts as 1 (not known).
double side_weight(double handedness, double presence, double palm_score);
double side_weight(const TrackedHand& h);

// One track's side, frame by frame.
class SideVote {
 public:
  void add(double handedness, double weight);
  bool decided() const { return decided_; }
  bool left() const;          // the side decided, or the sum's sign until decided
  double vote() const { return vote_; }  // summed signed weight (> 0: right)
  int frames() const { return frames_; }
  int decided_at() const { return decided_at_; }  // the track's frame (0 = first) it was decided in; -1
  int revisions() const { return revisions_; }
  double strength() const;    // evidence for left() less that against it

 private:
  double vote_ = 0, right_w_ = 0, left_w_ = 0, against_ = 0;
  bool decided_ = false, left_ = false;
  int frames_ = 0, decided_at_ = -1, revisions_ = 0;
};

struct TrackSide {
  int track_id = -1;
  double vote = 0;     // summed signed weight over its frames (> 0: right)
  int frames = 0;      // frames the track has a hand in
  bool left = false;
  int lane = 0;          // which output track of its side (0: "right"/"left")
  bool flipped = false;  // got the side opposite its decision (lost a conflict)
  int decided_at = -1;   // the track's frame its side was first decided in (-1: only at its end)
  int revisions = 0;     // times strong contrary evidence changed the decided side
};

std::map<int, TrackSide> assign_sides(const std::vector<FrameHands>& frames);

// "right", "left", "right_1", "left_1", ...: the output track a tracker's track is written to.
std::string output_track_id(bool left, int lane);
inline std::string output_track_id(const TrackSide& s) { return output_track_id(s.left, s.lane); }

}  // namespace haptic::detect
