#pragma once
// The embedded demo's inputs, made from nothing: the synthetic hand model, a short video of a
// right and a left synthetic hand moving along known 3D paths in front of a textured wall, the
// tight boxes of the rendered hands, their true camera-space joints, and a small random-weight
// network. Deterministic from a seed. Optionally the camera moves (host/demo_camera.h) and the
// true camera poses come with it.
#include "host/boxes_file.h"
#include "host/demo_camera.h"
#include "model/io/weights.h"
#include "model/mano/mano_model.h"

#include <Eigen/Core>

#include <string>
#include <vector>

namespace haptic {

struct DemoScene {
  std::string video;    // demo_input.mp4
  std::string boxes;    // demo_boxes.json
  std::string weights;  // demo_weights.safetensors (random network + synthetic hand, mano.*)
  std::string truth;    // folder of <track>.npz with the true joints (for `haptic eval`)
  int frames = 0;
  // The moving camera's truth: camera_poses.json (a JSON list of per-frame 4x4 world-to-camera
  // matrices, row-major, metres; "" for the static camera) and the same in memory.
  std::string poses;
  std::vector<Eigen::Matrix4d> cam_T_world;  // identity per frame for the static camera
  std::vector<std::vector<Box>> hand_boxes;  // per frame, the boxes written to demo_boxes.json
  Intrinsics intrinsics;
};

// The demo network: the tiny configuration with random weights whose readout is shrunk, so
// its predictions stay near the init buffers (an upright open hand filling its box): the
// pipeline around it is real, the estimates are not.
Weights demo_weights(const ManoModel& hand, uint64_t seed);

// camera: null for the static camera over the scrolling wall (the demo's default, unchanged);
// else the moving camera over the static wall.
DemoScene make_demo_scene(const std::string& dir, uint64_t seed, int frames, const DemoCameraPath* camera = nullptr);

}  // namespace haptic
