#pragma once
// The list of videos of `haptic batch`. Two spellings:
//   text: one video a line, `video [boxes|-] [name] [fx fy cx cy]` (1, 2, 3, 6 or 7 fields
//         separated by blanks; a field with blanks in "double quotes", \" and \\ inside them);
//         `#` starts a comment; blank lines are skipped.
//   JSON: a list of objects {"video", "boxes"?, "name"?, "intrinsics"?: {"fx", "fy"?, "cx"?, "cy"?},
//         "camera_poses"?, "camera_poses_format"?, "camera_poses_match"?, "camera_poses_t0"?,
//         "camera_poses_scale"?, "camera_motion"?} (a file whose first non-blank character is
//         '['). The camera fields are JSON-only: `haptic run`'s --camera-poses, -format, -match,
//         -t0, -scale and --camera-motion for that video, their values checked by the same checks
//         (host/camera/camera_options.h); camera_poses with camera_motion "estimate" is refused,
//         and so is a camera_poses_* field without camera_poses.
// A video without boxes (a lone path, "-" in the boxes field, no "boxes" key) has its hands
// detected by the tracker first (its boxes and keypoints kept in DIR/<name>/inputs/).
// Relative paths are relative to the manifest's folder. Output names must be plain folder names
// (no '/', not starting with '.', not a report's file name); a video without a name is named
// after its file's stem, made unique in manifest order with -2, -3, ... Names are unique over
// the whole manifest, so every shard agrees on them. Files are not opened here: a missing video
// is that video's failure, not the batch's (so is a missing or bad pose file).
#include "host/camera/camera_options.h"
#include "host/trajectory.h"

#include <string>
#include <vector>

namespace haptic {

struct ManifestEntry {
  std::string video, boxes, name;  // boxes empty: detected
  IntrinsicsFlags intrinsics;  // per video; each given value overrides the command line's
  // The video's camera fields (JSON only; poses resolved like boxes). camera.motion is the
  // entry's own when camera_motion_given, else the batch's --camera-motion applies to an entry
  // without poses (an entry with poses keeps "none": its poses are its world frame).
  CameraCli camera;
  bool camera_motion_given = false;
  int index = 0;               // 0-based position in the manifest (sharding)
  std::string where;           // "manifest.txt:12" or "manifest.json: [3]" for messages
};

// InputError naming the file, the line (or list index) and the field.
std::vector<ManifestEntry> read_manifest(const std::string& path);
std::vector<ManifestEntry> parse_manifest(const std::string& text, const std::string& path,
                                          const std::string& base_dir);

// Empty when `name` can be an output folder, else why not.
std::string bad_output_name(const std::string& name);

}  // namespace haptic
