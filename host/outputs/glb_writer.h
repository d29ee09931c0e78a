#pragma once
// `<id>.glb` (SPEC §5): the track as an animated mesh for Blender, three.js and other glTF 2.0
// viewers, written with tinygltf.
//
// Layout. Every valid frame is one morph target holding that frame's exact positions and
// normals; the animation sets the weights one-hot per frame with STEP interpolation, so each
// frame shows exactly its mesh. Frame f is shown from (f - 1/2) / fps to (f + 1/2) / fps (the
// first from 0, the last until (T - 1/2) / fps), so that a viewer sampling at exactly f / fps
// gets frame f despite the float rounding of key times. WebGL2 guarantees only 256 texture-array
// layers, which three.js uses for morph targets, so frames are split into chunks of at most
// `max_targets_per_mesh`, one mesh and node per chunk; a STEP scale animation shows a chunk's
// node (scale 1) only during its own valid frames and hides it (scale 0) otherwise, which also
// hides the hand on frames without a result. Sizes stay linear in the frame count.
//
// Coordinates: the scene is the run's world frame (issue 18; the camera frame when the run has
// no camera poses): world_vertices with glTF's axes. glTF is y up with the camera looking along
// -z; our (OpenCV) axes are y down, z forward, so (x, y, z) -> (x, -y, -z), a rotation, which
// keeps the faces' winding (front faces counter-clockwise, as MANO's are seen from outside). A
// perspective camera node "video_camera" has the video's vertical field of view (from f_x and
// c_y) and stands where the video's camera stood: its node's rotation and translation are
// world_T_cam in glTF axes, animated per frame (STEP, keyed like the meshes) when the camera
// moves, so "look through the camera" lines the hand up with the video on every frame.
#include "host/outputs/track_result.h"

#include <string>

namespace haptic {

struct GlbOptions {
  int max_targets_per_mesh = 256;
};

// Throws InputError naming `path` when fps is not positive, the track has no valid frame, or
// the file cannot be written (then no file is left).
void write_track_glb(const std::string& path, const TrackResult& t, float fps,
                     const GlbOptions& options = {});

}  // namespace haptic
