#pragma once
// `<id>_side.mp4` (SPEC §5): the hand seen from the side, like the HaPTIC paper's trajectory
// figures. The view looks along -x (from the camera's right), so depth z runs to the right and
// the camera's y stays down: motion towards and away from the camera, the part a monocular
// method gets wrong, is plain to see. Orthographic, fitted once to the bounding box of every
// valid frame's mesh so the view does not move. The wrist (joint 0) trajectory up to the
// current frame is drawn as a red curve over the mesh, broken where frames have no result,
// on a plain background with a 3D-scale grid and an axes hint.
#include "host/outputs/rasterizer.h"
#include "host/outputs/track_result.h"

#include <opencv2/core.hpp>

#include <functional>
#include <vector>
#include <string>

namespace haptic {

struct SideViewCamera {
  Projection proj;      // orthographic, on the view coordinates below
  float grid_step = 0;  // metres between grid lines
  float z_lo = 0, z_hi = 0, y_lo = 0, y_hi = 0;  // camera-space extent the view shows

  // Camera space (x, y, z) -> view space (z, y, -x): right, down, forward of the side camera.
  static void to_view(const float* xyz, float* out, int n);
  cv::Point2f project(const float* xyz) const;  // a camera-space point to pixels

  // Fits the view to every valid frame's vertices and the `extra` points (n x 3, camera space).
  // A track without any valid frame (and no extra point) gets a default 1 m box around z = 1.
  static SideViewCamera fit(const TrackResult& t, int width, int height, const std::vector<float>& extra = {});
};

// Frame `t` of the side view (CV_8UC3, width x height).
cv::Mat render_side_frame(const TrackResult& tr, const SideViewCamera& cam, int t, int width,
                          int height, int track_index = 0);

// The same drawn with a scratch rasteriser of the frame's size (reused across frames).
cv::Mat render_side_frame(const TrackResult& tr, const SideViewCamera& cam, int t, Rasterizer& r,
                          int track_index = 0);

// Writes all tr.frames frames. Throws InputError naming `path` on a bad size or fps or a file
// that cannot be written; nothing is left behind then.
// `on_frame` (optional) is called after each frame is encoded (progress).
void write_side_video(const std::string& path, const TrackResult& tr, int width, int height,
                      float fps, int track_index = 0,
                      const std::function<void(int)>& on_frame = nullptr);

// The world-frame side view `<id>_world_side.mp4` (issue 18), written when the camera moves:
// the hand's world trajectory, which the camera's own motion no longer mixes into, seen from
// the side of frame 0's camera (the world expressed in frame 0's camera axes, then the view
// above), with the camera's centre over time as a blue curve and its viewing direction at the
// current frame as an arrow. The view is fitted to the hand and the camera path together.
struct WorldSideView {
  TrackResult view;              // the track with vertices and joints in frame 0's camera axes
  std::vector<float> centres;    // (T, 3) each frame's camera centre in the same axes
  std::vector<float> forward;    // (T, 3) each frame's viewing direction (unit) in the same axes
};
WorldSideView world_side_view(const TrackResult& tr);
cv::Mat render_world_side_frame(const WorldSideView& w, const SideViewCamera& cam, int t, Rasterizer& r,
                                int track_index = 0);
void write_world_side_video(const std::string& path, const TrackResult& tr, int width, int height,
                            float fps, int track_index = 0,
                            const std::function<void(int)>& on_frame = nullptr);

}  // namespace haptic
