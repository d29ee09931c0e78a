#pragma once
// `haptic batch` without the command line: many videos through one loaded network.
//
// Threads: `jobs` workers each take the next video, open it, plan it (boxes, smoothing) and
// decode and preprocess it into window clips, pushed into a bounded queue; this thread pops
// windows, groups up to `max_clips` clips from whatever videos are ready into one network call
// and hands each finished video to a writer thread, which lifts, writes into the staging
// folder and commits it (host/batch/video_dir.h). A window's clips always stay together, and
// each clip's outputs depend on that clip alone, so the grouping changes no result: every
// DIR/<name>/ holds what `haptic run` writes for that video.
#include "host/batch/manifest.h"
#include "host/detect/detect_inputs.h"
#include "host/run_pipeline.h"

#include <nlohmann/json.hpp>

#include <string>
#include <vector>

namespace haptic {

struct BatchOptions {
  RunOptions run;  // shared by every video; video, boxes, out and camera are set per video
  // --camera-motion: the camera motion of entries that give neither camera_poses nor
  // camera_motion (an entry's own camera_motion wins, and an entry's poses are its world frame).
  std::string camera_motion = "none";
  std::string out;
  int jobs = 2;
  int max_clips = 8;  // clips (track windows) per network call
  // A window of more clips than this cannot run on the device at all (its buffers would pass
  // the device's limit of device_buffer_limit bytes): that video fails. Only with a limit.
  int device_clip_limit = 0;
  uint64_t device_buffer_limit = 0;
  bool force = false;
  bool quiet = false;
  std::string backend;
  // Identifies the model (weights hash, hand model) in each video's completion fingerprint.
  nlohmann::json model_fingerprint;
  // Finds the hands of videos that come without boxes (shared by the workers); null: such a
  // video fails.
  detect::InputDetector* detector = nullptr;
  nlohmann::json detector_fingerprint;  // its models and settings
};

struct VideoRecord {
  std::string name, video, boxes, where;
  std::string camera;  // its camera source: "none", "poses: FILE" or "estimate" (describe_camera)
  // "done" (computed now), "complete" (by an earlier run, or by another process while this one
  // ran), "failed", "held" (another live process holds its lock: that process computes it)
  std::string status;
  std::string error;
  std::string held_by;  // for "held": the holder, "host H pid P"
  // What its outputs are recorded with (video_fingerprint): the reports tell a folder that
  // another process completed from an older one by it.
  nlohmann::json fingerprint;
  int64_t frames = 0;
  int tracks = 0;
  double seconds = 0;  // from its first decoded frame to its commit
};

struct BatchResult {
  std::vector<VideoRecord> videos;  // manifest order
  int64_t frames = 0;               // of the videos computed now
  double wall = 0;
  // Thread-seconds per stage, summed over the threads that ran it.
  double decode = 0, preprocess = 0, device = 0, write = 0;
  int64_t device_calls = 0, clips = 0;
  std::string device_name;
};

// The fingerprint a video's outputs are recorded with: what it was made from (paths, the
// boxes file's hash, the video's size) and every option that changes its files.
nlohmann::json video_fingerprint(const ManifestEntry& e, const BatchOptions& o);

// The camera options of an entry: its own fields, with the batch's --camera-motion for an
// entry that gives neither poses nor a camera_motion of its own.
CameraCli entry_camera(const ManifestEntry& e, const BatchOptions& o);

// The per-video options: the shared ones, the entry's paths, intrinsics and camera (the
// CameraInput `haptic run` makes of the same options), `out`.
RunOptions entry_options(const ManifestEntry& e, const BatchOptions& o, const std::string& out);

// Runs every entry that is not complete yet (all with force), each under its lock
// (host/batch/video_lock.h): an entry whose lock another live process holds is left to it
// ("held"), and one that another process completed since the start is "complete". A video's
// failure is recorded
// in its VideoRecord and the others go on; a device failure stops the batch (after the
// videos already finished are committed) and is rethrown.
BatchResult run_batch(const std::vector<ManifestEntry>& entries, const BatchOptions& o, Network& net,
                      const ManoModel& mano);

}  // namespace haptic
