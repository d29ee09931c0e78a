#pragma once
// The 2D keypoints that `haptic refine` fits, one JSON file:
//   {"tracks": {"<track id>": [ frame, frame, ... one per frame of the run ]}}
// where a frame is null (no keypoints) or a list of K points (K = 21, OpenPose order: 0 wrist,
// 1-4 thumb, 5-8 index, 9-12 middle, 13-16 ring, 17-20 pinky), and a point is
// [x, y, confidence] in pixels of the original (unmirrored) frame, or null (not detected).
// Points whose confidence is below the threshold are ignored, so detectors' low scores and
// [0, 0, 0] placeholders are both fine. Every error is an InputError naming the file, the track,
// the frame and the point.
#include <cstdint>
#include <map>
#include <string>
#include <vector>

namespace haptic::refine {

struct TrackKeypoints {
  int frames = 0, K = 0;
  std::vector<float> xyc;  // (frames, K, 3); a missing frame or point has confidence 0
  std::vector<uint8_t> present;  // (frames) 0 where the frame was null
};

struct KeypointsFile {
  std::map<std::string, TrackKeypoints> tracks;
};

KeypointsFile read_keypoints_file(const std::string& path, int K);
KeypointsFile parse_keypoints_json(const std::string& text, const std::string& path, int K);

// Each track of the file must be a track of the run (a name that matches none is most likely
// a typo) with exactly the run's number of frames. run_frames: track id -> frames.
void check_keypoints_against_run(const KeypointsFile& kp, const std::map<std::string, int>& run_frames,
                                 const std::string& path);

}  // namespace haptic::refine
