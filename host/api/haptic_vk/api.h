#pragma once
// haptic_vk: haptic-vk as a library. 4D hand trajectories (HaPTIC) from a monocular video on
// any Vulkan device or the CPU, the same computation as the `haptic` program:
//
//   haptic_vk::Model model({.weights = "haptic.safetensors"});
//   haptic_vk::RunOutput out = model.run("video.mp4", {.boxes = "boxes.json"});
//   for (const haptic_vk::Track& t : out.tracks) use(t.id, t.arrays.at("joints"));
//
// This header is the library's whole public interface: standard C++20 only (no OpenCV, Vulkan
// or Eigen types), every array a plain owned buffer in C order.
//
// Errors: bad input from the caller (a file, an option, an array's dtype or shape) throws
// haptic_vk::InputError whose message is the one `haptic` prints after "haptic: error: ";
// every other failure (no device, an I/O error, a device error) throws std::runtime_error.
// Options that the program spells --window, --fx, ... keep those names in messages.
//
// Threads: a Model runs one call at a time (calls on one Model are serialised); separate
// Models and the free functions may run concurrently. Nothing is printed on stderr: progress
// is reported through the callbacks below.
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace haptic_vk {

// The caller's input is wrong; what() names the file or option, the field and what was expected.
struct InputError : std::invalid_argument {
  using std::invalid_argument::invalid_argument;
};

// An n-dimensional array in C order that owns its bytes. `dtype` is numpy's name for it:
// "float32", "float64", "int64", "int32", "int16", "int8", "uint8", "uint32", "bool", "float16".
struct Array {
  std::string dtype;
  std::vector<int64_t> shape;
  std::vector<std::uint8_t> bytes;  // size() * itemsize() bytes

  int64_t size() const;      // the element count (1 for a 0-d array)
  size_t itemsize() const;   // bytes per element of dtype
};
using Arrays = std::map<std::string, Array>;

// A read-only view of the caller's memory: C order, no gaps, `dtype` as in Array.
struct ArrayView {
  const void* data = nullptr;
  std::string dtype;
  std::vector<int64_t> shape;
};

// A video held in memory: `count` frames of height x width 8-bit RGB, C order
// (count, height, width, 3) with no gaps. Not copied: it must stay alive and unchanged during
// the call that reads it.
struct Frames {
  const std::uint8_t* rgb = nullptr;
  int64_t count = 0;
  int height = 0, width = 0;
  double fps = 30;  // only recorded; the outputs do not depend on it
};

// Stage ("detect", "network"), work done and total (frames). Called on the computing thread.
// An exception it throws stops the call and propagates out of it.
using ProgressFn = std::function<void(const std::string& stage, int64_t done, int64_t total)>;

// One Vulkan device, as `haptic devices` lists it.
struct Device {
  uint32_t index = 0;
  std::string name, type, driver;  // type: "discrete", "integrated", "virtual", "cpu", "other"
  uint32_t api_major = 0, api_minor = 0, api_patch = 0;
  bool storage_16bit = false, shader_float16 = false, cooperative_matrix = false, coop_matmul_f16 = false;
  uint32_t subgroup_size = 0, max_shared_memory = 0, max_workgroup_invocations = 0;
  uint64_t device_local_bytes = 0, host_bytes = 0, max_storage_buffer_range = 0;
  bool timestamps = false;
  bool chosen = false;  // the one a run would use (`device`, else HAPTIC_VK_DEVICE, else by type)
};

// Every Vulkan device found (none: an empty list); `device` >= 0 marks that one as chosen.
std::vector<Device> devices(int device = -1);

struct ModelOptions {
  std::string weights;           // .safetensors from `haptic convert`
  std::string mano;              // hand model file; empty: the weights' own mano.* tensors
  std::string backend = "auto";  // "auto", "vulkan" or "cpu"
  int device = -1;               // Vulkan device index; -1: the best by type
  // The matrix products' arithmetic, as `--precision`: "f32", "f16" (Vulkan's fp16 weights),
  // "bf16" (the CPU path's bf16 products) or "auto"; a backend that lacks it is an InputError.
  std::string precision = "f32";
  bool f16 = false;              // the same as precision "f16" (with another precision: an error)
};

// The hand tracker (MediaPipe Hands) options, as `haptic detect` / `haptic run` take them.
struct DetectOptions {
  std::string model = "full";  // "full" or "lite"
  std::string models_dir;      // empty: $HAPTIC_MODELS, else ~/.cache/haptic-vk/models
  int max_hands = 2;
  int palm_batch = 0;          // 0: the device's preference
  ProgressFn progress;
};

struct RunOptions {
  // The hand boxes (SPEC §5): a boxes file (JSON or CSV), or the JSON text of one; neither:
  // the hand tracker finds them first (with `detector`).
  std::string boxes;
  std::optional<std::string> boxes_json;
  std::optional<float> fx, fy, cx, cy;  // intrinsics; unset: the boxes', else the defaults
  std::string uplift = "haptic";        // "haptic" or "weak2full"
  std::optional<int> window;            // frames per network window; unset: the weights'
  float box_scale = 1.f;
  double min_track_frames = 0.5;        // a track needs its own box in this fraction of frames
  std::string smoothing = "official";   // "official" or "none"
  bool skip_bad_images = false;
  DetectOptions detector;
  ProgressFn progress;                  // stage "network" (and "detect" without boxes)
};

// One hand track: the arrays and strings of <id>.npz (SPEC §5), exactly its keys and dtypes.
struct Track {
  std::string id;
  Arrays arrays;                              // valid, boxes, joints, vertices, ...
  std::map<std::string, std::string> strings; // "side"
};

struct RunOutput {
  std::vector<Track> tracks;
  std::vector<std::string> skipped;  // tracks or frames left out, and why
  int64_t frames = 0;
  int window = 0;                    // the T used
  std::string boxes_json;            // the hand tracker's boxes.json (empty when boxes were given)
};

// The network and hand model, loaded once and reused for any number of videos.
class Model {
 public:
  explicit Model(const ModelOptions& options);
  ~Model();
  Model(Model&&) noexcept;
  Model& operator=(Model&&) noexcept;

  const std::string& backend() const;  // "vulkan" or "cpu" (auto resolved)
  const std::string& precision() const;         // "f32", "f16" or "bf16" (auto resolved)
  const std::string& precision_choice() const;  // why, as summary.json's precision_choice
  std::string device_name() const;
  const std::string& weights_hash() const;  // FNV-1a 64 of the weight file, hex
  int num_frames() const;                   // the default window T of the weights

  // `haptic run` without writing files: per track the arrays of <id>.npz.
  RunOutput run(const std::string& video, const RunOptions& options);
  RunOutput run(const Frames& video, const RunOptions& options);

  // `haptic forward`: the bare network on img and orig_img, float32 (B, T, 3, S, S); the
  // arrays of its output npz.
  Arrays forward(const ArrayView& img, const ArrayView& orig_img);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// `haptic mano`: vertices (N,778,3) and joints (N,21,3) of a hand model file for
// global_orient (N,1,3,3), hand_pose (N,15,3,3), betas (N,10).
Arrays mano(const std::string& mano_file, const ArrayView& global_orient, const ArrayView& hand_pose,
            const ArrayView& betas, const std::string& backend = "auto");

// `haptic detect` without writing files: the boxes.json and keypoints.json documents as text.
struct Detection {
  std::string boxes_json, keypoints_json;
  int64_t frames = 0, palm_frames = 0, hand_frames = 0;
  int tracks = 0;
};
Detection detect(const std::string& video, const DetectOptions& options = {},
                 const std::string& backend = "auto", int device = -1);
Detection detect(const Frames& video, const DetectOptions& options = {},
                 const std::string& backend = "auto", int device = -1);

// `haptic eval --json`'s document as text: `pred` a <track>.npz or run folder, `gt` an npz or
// folder of them; clip length in frames; units "mm", "cm" or "m".
std::string evaluate(const std::string& pred, const std::string& gt, int64_t clip = 60,
                     const std::string& units = "mm");
// The same on arrays in memory: per track id its arrays by name (those of <track>.npz for the
// prediction; joints, valid?, keypoints_2d? and boxes? for the ground truth). Every track on
// either side needs its namesake on the other; messages call them pred['<id>'] and gt['<id>'].
using TrackArrays = std::map<std::string, ArrayView>;
std::string evaluate(const std::map<std::string, TrackArrays>& pred, const std::map<std::string, TrackArrays>& gt,
                     int64_t clip = 60, const std::string& units = "mm");

}  // namespace haptic_vk
