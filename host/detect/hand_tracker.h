#pragma once
// MediaPipe Hands' video pipeline (modules/hand_landmark/hand_landmark_tracking_cpu.pbtxt) over
// any HandModels backend, plus stable track ids:
//  - palm detection runs only when fewer hands were tracked into this frame than max_hands; its
//    first max_hands detections (best first) become ROIs;
//  - those ROIs and the ones tracked from the previous frame's landmarks are associated at IoU 0.5
//    (tracked ROIs win, rect_association.h);
//  - the landmark model runs on every ROI, all of a frame's crops in one batch; a hand whose
//    presence is not above min_presence is dropped; the others give the next frame's ROIs.
// Track ids (not MediaPipe's): a tracked ROI keeps the id of the hand it came from. A hand that
// appears from a palm detection takes the id of a recently lost track when one is near: lost at
// most max_gap frames ago (frames in which it was missing) and its last box's centre within
// reid_distance times that box's longer side of the new box's centre; the nearest such track
// wins, each lost id is given out once. Otherwise it gets a new id (0, 1, 2, ... in order of
// appearance). Sides are decided per track afterwards (hand_sides.h).
// Duplicates (not in MediaPipe's legacy graph; its Tasks HandLandmarker has a similar
// HandLandmarksDeduplicationCalculator): the association compares ROIs, and a palm ROI of a
// tracked hand can differ enough from the tracked ROI (IoU <= 0.5: another size or rotation) to
// survive it; both crops then find the same hand. So after the landmarks, two hands of a frame
// whose landmark boxes overlap with IoU > merge_iou are one hand: the one of the longer-lived
// track is kept (a tracked hand before a new one from a palm; equal: the higher presence), the
// other dropped before it gets an id or gives a next ROI, so it never becomes a track of its own.
#include "host/detect/hand_landmarks.h"
#include "host/detect/hand_models.h"
#include "host/detect/palm_detections.h"
#include "host/detect/rect_association.h"

#include <opencv2/core.hpp>

#include <vector>

namespace haptic::detect {

struct TrackerOptions {
  int max_hands = 2;            // num_hands
  float min_detection = 0.5f;   // palm min_score_thresh
  float min_presence = 0.5f;    // presence threshold (strict >)
  int max_gap = 15;             // frames a lost id waits to be found again (0.5 s at 30 fps)
  float reid_distance = 1.0f;   // how near a re-found hand must be, in lost-box long sides
  // Landmark-box IoU above which two hands of a frame are one (see above). 0.5 is the IoU at
  // which MediaPipe's own association takes two ROIs for one hand. The duplicate the issue saw
  // overlapped at about 0.65; two distinct hands rarely overlap so much (one in front of the
  // other), and then the hidden one is dropped for those frames and re-found with its id within
  // max_gap. Above 1: never merge (MediaPipe's legacy graph).
  float merge_iou = 0.5f;
};

// One hand found in a frame.
struct TrackedHand {
  int track_id = -1;
  bool from_palm = false;   // its ROI came from this frame's palm detection
  NormRect roi;             // the ROI its landmarks were found in
  HandLandmarks landmarks;  // in the image (normalised), world in metres
  NormRect next_roi;        // the ROI it gives the next frame
  // The palm detector's score for this hand: of this frame's palm detection where it came from
  // or was seen again, else the last one its track had (rect_association.h).
  float palm_score = 0;
  std::array<float, 2 * kLandmarks> pixels{};  // x, y of each landmark in pixels
  AaBox box;                // min/max of the 21 landmarks in pixels
};

struct FrameHands {
  std::vector<TrackedHand> hands;  // in the association's order
  bool palm_ran = false;
  std::vector<PalmDetection> palms;  // this frame's palm detections (all, best first) when it ran
  // Hands dropped as duplicates of a kept one (merge_iou): kept track id (-1: a new hand), IoU.
  struct Merged {
    int kept_track = -1, dropped_track = -1;
    float iou = 0;
  };
  std::vector<Merged> merged;
};

// The palm model's input for a frame: the whole image letterboxed to 192x192, zero border
// (kPalmInput² x 3 floats at `out`); returns the letterbox to undo on the detections.
Letterbox palm_tensor(const cv::Mat& rgb, float* out);

// A frame's palm outputs computed ahead of HandTracker::process (with the letterbox of its
// input), by a caller that ran several frames' palm passes in one call.
struct PalmAhead {
  const PalmRaw* raw = nullptr;
  Letterbox pad;
};

class HandTracker {
 public:
  HandTracker(HandModels& models, TrackerOptions opt = {});
  // One frame: 8-bit RGB (CV_8UC3), every frame of a video the same size. Calls models.palm()
  // at most once and models.landmarks() at most once. `palm`: this frame's palm outputs when a
  // caller ran the palm model ahead for several frames in one call (detect_video does); used
  // only when the frame needs palm detection, in place of calling the model.
  FrameHands process(const cv::Mat& rgb, PalmAhead palm = {});
  // Whether the next frame will run palm detection (fewer hands tracked than max_hands).
  bool wants_palm() const { return static_cast<int>(prev_.size()) < opt_.max_hands; }
  int frames_processed() const { return frame_; }

 private:
  // Where and when each id was last seen; seen_[id].id == id.
  struct Seen {
    int id = -1, last_frame = 0;
    AaBox box;
    int frames = 0;  // frames it has been found in
  };
  void assign_new_ids(std::vector<TrackedHand>& hands);
  void merge_duplicates(FrameHands& out);

  HandModels& models_;
  TrackerOptions opt_;
  std::vector<TrackedRect> prev_;  // ROIs tracked into the next frame, with their ids
  std::vector<Seen> seen_;
  int next_id_ = 0, frame_ = 0;
  std::vector<float> palm_input_, crops_;
};

}  // namespace haptic::detect
