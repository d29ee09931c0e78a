#pragma once
// The whole of `haptic detect` on any HandModels backend: read the video, track every frame,
// settle the sides, write DIR/boxes.json and DIR/keypoints.json and (unless told not to)
// DIR/detect.mp4. `haptic run --video` without boxes can call this and then read the boxes.
#include "host/detect/detect_outputs.h"
#include "host/detect/hand_models.h"
#include "host/detect/hand_tracker.h"

#include <functional>
#include <map>
#include <string>
#include <vector>

namespace haptic { class VideoSource; }

namespace haptic::detect {

struct DetectOptions {
  TrackerOptions tracker;
  // Frames whose palm passes run in one call while the tracker keeps asking for palm detection
  // (fewer hands than max_hands: every frame with one hand in view). Worth it where a batch
  // costs less per image than one image (a GPU); a frame that turns out not to need its pass
  // wastes it. 0: the models' preference (HandModels::preferred_palm_batch).
  int palm_batch = 0;
  bool video = true;   // write detect.mp4
  int video_size = 1280;  // detect.mp4's long side at most (0: the video's own), as run's overlay
  bool quiet = false;  // no progress lines
};

struct DetectResult {
  int64_t frames = 0;
  int64_t palm_frames = 0;         // frames on which palm detection ran
  int64_t hand_frames = 0;         // (frame, hand) pairs found
  int tracks = 0;                  // tracker ids given out
  std::vector<SideTrack> sides;    // what boxes.json / keypoints.json hold
  std::vector<FrameHands> per_frame;
  std::map<int, TrackSide> side_of;  // the tracker's ids and the side each settled on
  double track_ms = 0;             // wall time of the tracking pass
  double write_ms = 0;             // wall time of writing the files and detect.mp4 (detect_video)
};

// `video`: anything VideoSource opens (a video file or a folder of images). Creates out_dir.
// Errors naming the file are InputError.
DetectResult detect_video(const std::string& video, const std::string& out_dir, HandModels& models,
                          const DetectOptions& opt = {});

// The tracking and the sides alone, on a video the caller opened (from its current position to
// the end), writing nothing: what detect_video writes is made from this. An empty video is an
// InputError naming src.path(). `on_frame` (optional): frames done and the video's frames.
DetectResult track_video(VideoSource& src, HandModels& models, const DetectOptions& opt,
                         const std::function<void(int64_t, int64_t)>& on_frame = {});

}  // namespace haptic::detect
