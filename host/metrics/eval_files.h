#pragma once
// The inputs of `haptic eval`: which prediction goes with which ground truth, and reading one
// pair of npz files into the metrics' terms with every shape and value checked. Every problem is
// an InputError naming the file and the array.
#include "host/metrics/trajectory_metrics.h"
#include "model/io/array.h"

#include <optional>
#include <string>
#include <vector>

namespace haptic::metrics {

struct TrackPair {
  std::string id;  // the prediction's file name without ".npz"
  std::string pred_path;
  std::string gt_path;
};

// `pred` and `gt` are each an npz file or a folder of `<track>.npz`. Folder with folder: every
// track on either side needs its namesake on the other. A folder against a file: the folder must
// hold exactly one track. A file against a folder: the folder's file of the same name.
std::vector<TrackPair> pair_tracks(const std::string& pred, const std::string& gt);

struct TrackData {
  Trajectory pred, gt;
  std::optional<Keypoints2D> pred_2d, gt_2d;  // both set when the ground truth allows PCK
  std::optional<Trajectory> pred_world, gt_world;  // both set when both files give world joints
};

// Prediction: `joints` (T,J,3), optional `valid` (T,) (bool or numbers, non-zero = valid), and
// `keypoints_2d` (T,J,2) when PCK is computed. Ground truth: `joints` (T,J,3) metres, optional
// `valid` (T,), and for PCK `keypoints_2d` (T,J,2 or 3, the third column a confidence; points at
// confidence <= 0 are unlabelled) with `boxes` (T,4) x1,y1,x2,y2. Frames marked valid must hold
// finite values and, for PCK, a box of positive size.
// World joints (W-MPJPE, issue 18), on either side: `world_joints` (T,J,3) metres, else
// `cam_T_world` (T,4,4) world -> camera with `joints`, x_world = R^T (x_cam - t); W-MPJPE is
// computed when both files give them.
TrackData load_track(const TrackPair& pair);
// The same on arrays already in memory; `pred_where` and `gt_where` name them in messages.
TrackData track_data(const ArrayMap& pred, const std::string& pred_where, const ArrayMap& gt,
                     const std::string& gt_where);

}  // namespace haptic::metrics
