#pragma once
// Camera poses given by the user (`haptic run --camera-poses FILE`, issue 18), each format read
// in its own convention and turned into the run's CameraTrajectory (cam_T_world per frame):
//   TUM RGB-D   text, one pose a line `t tx ty tz qx qy qz qw`: the camera's pose IN the world
//               (world_T_cam, Hamilton quaternion, scalar last), so cam_T_world is its inverse.
//               Matched to frames by line (`index`: one line per frame, in order) or by time
//               (`time`: frame f is at t0 + f / fps, t0 given (--camera-poses-t0: the timestamp
//               of the video's first frame, e.g. 0 for times counted from the video's start) or
//               else the first line's timestamp; the nearest pose within half a frame; frames
//               without one are gaps).
//   COLMAP      images.txt: `IMAGE_ID QW QX QY QZ TX TY TZ CAMERA_ID NAME` then a line of 2D
//               points, world -> camera (scalar first). Matched by NAME: when the video is a
//               folder of images, to its file names (the base name); otherwise the last number
//               in NAME is the frame number, counted from 1 as `ffmpeg ... frame_%05d.png`
//               writes them, or from 0 when some NAME has the number 0. Unregistered frames are
//               gaps.
//   JSON        a list of one 4x4 world -> camera matrix per frame (rows), `null` for a gap, or
//               {"cam_T_world": that list}.
// Translations are multiplied by `scale` (metres per file unit; default 1, files in metres; a
// COLMAP model has an arbitrary scale, so its metres are whatever that scale is).
// Checked: a quaternion's norm within kQuaternionNormTolerance of 1, a matrix's rotation
// orthonormal within kOrthonormalTolerance with determinant +1 and last row 0 0 0 1, every
// value finite, the count of poses against the video's frames. Each error is an InputError
// naming the file, the line or entry, and what was expected. Quaternions are normalised and
// matrices projected onto the nearest rotation, so every pose used is rigid.
// Gaps (frames without a pose) are filled: slerp of the rotation and linear interpolation of the
// camera centre between the nearest given poses before and after, the nearest pose before the
// first or after the last; such frames are marked `filled`. A file that gives no frame a pose is
// an error.
#include "host/camera/camera_trajectory.h"

#include <optional>
#include <string>
#include <vector>

namespace haptic {

// |‖q‖ - 1| allowed: files print 4 to 6 decimals, so a unit quaternion's printed norm is off by
// at most ~4 * 5e-5 = 2e-4; a norm off by more than 1e-3 is not a rotation written out.
constexpr double kQuaternionNormTolerance = 1e-3;
// max |RᵀR - I| allowed: a rotation printed with 6 significant digits is off by ~1e-6 per entry,
// squared sums of three such give ~1e-5; 1e-4 passes any printed rotation and refuses a scaled or
// sheared matrix (scale 1.0001 already gives 2e-4).
constexpr double kOrthonormalTolerance = 1e-4;

enum class PoseFormat { Auto, Tum, Colmap, Json };
enum class TumMatch { Index, Time };

struct PoseFileOptions {
  PoseFormat format = PoseFormat::Auto;  // Auto: .json -> JSON, "images.txt" or a COLMAP header -> COLMAP, else TUM
  TumMatch tum_match = TumMatch::Index;
  std::optional<double> tum_t0;          // Time matching: the timestamp of frame 0 (default: the first pose's)
  double scale = 1.0;                    // metres per unit of the file's translations
};

// What the poses are matched against.
struct PoseFrames {
  int64_t frames = 0;
  double fps = 0;                    // TUM time matching
  std::vector<std::string> images;   // the image folder's files in frame order (empty: a video file)
};

CameraTrajectory read_tum(const std::string& path, const PoseFrames& v, TumMatch match, double scale = 1.0,
                          std::optional<double> t0 = std::nullopt);
CameraTrajectory read_colmap_images(const std::string& path, const PoseFrames& v, double scale = 1.0);
CameraTrajectory read_pose_json(const std::string& path, const PoseFrames& v, double scale = 1.0);

// The format chosen by opts.format (Auto as above) and read.
CameraTrajectory read_camera_poses(const std::string& path, const PoseFrames& v, const PoseFileOptions& opts);
PoseFormat detect_pose_format(const std::string& path);

// Per frame an optional world -> camera pose: the given ones kept, the gaps filled as above.
// Throws InputError naming `where` when no frame has a pose.
CameraTrajectory fill_pose_gaps(const std::vector<std::optional<Eigen::Matrix4d>>& poses, const std::string& where);

}  // namespace haptic
