#pragma once
// The camera options as the user spells them (`haptic run`'s --camera-* flags, a `haptic batch`
// manifest entry's camera_* fields), the checks of their values, and the one CameraInput they
// make: run and batch share all three, so a video gets the same world frame from either.
#include "host/run_pipeline.h"

#include <CLI/CLI.hpp>

#include <optional>
#include <string>

namespace haptic {

struct CameraCli {
  std::string poses;            // --camera-poses FILE (empty: none)
  std::string format = "auto";  // --camera-poses-format auto|tum|colmap|json
  std::string match = "index";  // --camera-poses-match index|time
  std::optional<double> t0;     // --camera-poses-t0: the TUM timestamp of frame 0
  double scale = 1.0;           // --camera-poses-scale: metres per unit of the file
  std::string motion = "none";  // --camera-motion none|estimate (not with poses)
};

// The checks of each value; the empty string when it is allowed, else what was expected. The
// command line applies them to its options, the manifest to its fields (a number as its text).
CLI::Validator pose_format_check();
CLI::Validator pose_match_check();
CLI::Validator pose_t0_check();
CLI::Validator pose_scale_check();
CLI::Validator camera_motion_check();

// The CameraInput of checked values: the rotation estimate as the provider for "estimate", else
// the pose file (if any) with its format, matching and scale. InputError when poses and the
// estimate are both asked for (the callers refuse that first, each naming its own spelling).
CameraInput to_camera_input(const CameraCli& c);

// For reports: "none", "poses: FILE" or "estimate".
std::string describe_camera(const CameraCli& c);

}  // namespace haptic
