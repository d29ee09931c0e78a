#pragma once
// A tracked video as the files the rest of haptic reads (SPEC §5, README):
//  - DIR/boxes.json, the `haptic run` boxes format, {"tracks": [{"id", "side", "boxes"}]};
//  - DIR/keypoints.json, the `haptic refine` keypoints format, {"tracks": {"<id>": [frame...]}}.
// One output hand per side and lane ("right", "left", then "right_1", "left_1", ... for hands
// beyond two at once; one no track was settled on is left out): every track settled on it
// (hand_sides.h) contributes its frames, and such tracks never share a frame. A frame's box is the min/max of the hand's 21 landmarks in pixels (as the
// official demo boxes its ViTPose keypoints); its keypoints are the 21 landmarks in pixels, each
// with the hand's presence score as confidence (MediaPipe gives hands no per-landmark score;
// every kept hand has presence > 0.5, so refine's threshold keeps them all).
#include "host/boxes_file.h"
#include "host/detect/hand_sides.h"
#include "host/detect/hand_tracker.h"

#include <nlohmann/json.hpp>

#include <map>
#include <optional>
#include <string>
#include <vector>

namespace haptic::detect {

struct SideTrack {
  std::string id;  // "right", "left", "right_1", ... (output_track_id)
  bool left = false;
  std::vector<std::optional<Box>> boxes;  // per frame
  std::vector<int> track_ids;             // per frame: the tracker's id, -1 where no hand
  std::vector<float> keypoints;           // (frames, 21, 3) x, y, confidence; 0 where no hand
};

std::vector<SideTrack> side_tracks(const std::vector<FrameHands>& frames,
                                   const std::map<int, TrackSide>& sides);

// The project's in-memory boxes structure (as read_boxes_file gives it).
BoxesFile to_boxes_file(const std::vector<SideTrack>& tracks);

nlohmann::ordered_json boxes_json(const std::vector<SideTrack>& tracks);
nlohmann::ordered_json keypoints_json(const std::vector<SideTrack>& tracks);

// Writes DIR/boxes.json and DIR/keypoints.json, each whole or not at all.
void write_detect_files(const std::string& dir, const std::vector<SideTrack>& tracks);

}  // namespace haptic::detect
