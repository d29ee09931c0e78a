#include "host/camera/camera_options.h"

#include "host/camera/camera_motion.h"
#include "host/cli_checks.h"
#include "model/io/array.h"

namespace haptic {

CLI::Validator pose_format_check() { return CLI::IsMember({"auto", "tum", "colmap", "json"}); }
CLI::Validator pose_match_check() { return CLI::IsMember({"index", "time"}); }
CLI::Validator pose_t0_check() { return finite_number(false, "a timestamp in seconds"); }
CLI::Validator pose_scale_check() { return finite_number(true, "metres per unit"); }
CLI::Validator camera_motion_check() { return CLI::IsMember({"none", "estimate"}); }

CameraInput to_camera_input(const CameraCli& c) {
  if (!c.poses.empty() && c.motion == "estimate")
    throw InputError("camera poses " + c.poses + " and camera motion \"estimate\" exclude each other "
                     "(a video has one world frame)");
  CameraInput in;
  in.poses = c.poses;
  in.file.format = c.format == "tum"      ? PoseFormat::Tum
                   : c.format == "colmap" ? PoseFormat::Colmap
                   : c.format == "json"   ? PoseFormat::Json
                                          : PoseFormat::Auto;
  in.file.tum_match = c.match == "time" ? TumMatch::Time : TumMatch::Index;
  in.file.tum_t0 = c.t0;
  in.file.scale = c.scale;
  if (c.motion == "estimate") in.provider = estimated_camera_provider();
  return in;
}

std::string describe_camera(const CameraCli& c) {
  if (!c.poses.empty()) return "poses: " + c.poses;
  return c.motion == "estimate" ? "estimate" : "none";
}

}  // namespace haptic
