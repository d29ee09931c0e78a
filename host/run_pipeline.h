#pragma once
// `haptic run` as a library: one video and its boxes in, per-track 4D trajectories and every
// output file out (SPEC §3-§5). The network is loaded by the caller, so `haptic batch` runs many
// videos on one loaded model.
//
// The work is split into stages that `haptic batch` runs on different threads and interleaves
// across videos; infer_video chains them for one video:
//   plan_video      boxes read and checked against the video, tracks filled and smoothed, windows
//   WindowProducer  frames decoded in order, each window's crops and full frames as clip tensors
//   run_clips       any clips (of one video or several) as one network call, outputs per clip
//   assemble_tracks the slots of every window lifted to camera space, one TrackResult per track
//   write_outputs   the files
// Each clip's outputs depend on that clip only (the network has no cross-clip operation), so
// how clips are grouped into calls does not change the results.
#include "host/camera/camera_trajectory.h"
#include "host/camera/pose_files.h"
#include "host/outputs/track_result.h"
#include "host/track_boxes.h"
#include "host/trajectory.h"
#include "host/windows.h"
#include "model/network.h"

#include <nlohmann/json.hpp>

#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace cv { class Mat; }

namespace haptic {

class VideoSource;
class RunOutputFolder;
struct BoxesFile;
struct VideoPlan;
struct RunOptions;

// Where a run's camera poses come from (issue 18). plan_video resolves it into VideoPlan::camera
// once the video's frames, rate, intrinsics and boxes are known: `provider` when set, else the
// pose file, else the identity (source "identity": world outputs equal the camera ones).
struct CameraInput {
  std::string poses;     // --camera-poses FILE (empty: none)
  PoseFileOptions file;  // its format, TUM matching, metres per unit
  // Any source of a whole trajectory (e.g. `--camera-motion estimate` calling
  // estimate_camera_rotation with plan.intr and the plan's boxes); its result is checked against
  // the video's frame count (check_camera_trajectory) like a file's.
  std::function<CameraTrajectory(const VideoPlan&, const RunOptions&)> provider;
};

struct RunOptions {
  // out: the folder the files are written into (run_video: the final folder, built in a
  // staging sibling and swapped in; write_outputs: exactly there).
  std::string video, boxes, out;
  // The boxes as JSON text instead of a file (the Python module's dict); `boxes` then names
  // them in messages.
  std::optional<std::string> boxes_text;
  // write_outputs: where `out` will be moved once written (haptic batch's staging), so the paths
  // inside it are recorded in summary.json where they will be; empty: `out` stays.
  std::string final_out;
  Uplift uplift = Uplift::Haptic;
  IntrinsicsFlags intrinsics;
  float box_scale = 1.f;
  BoxSmoothing smoothing = BoxSmoothing::Official;
  int window = 0;            // T; 0 and not window_given: the weights' num_frames
  bool window_given = false; // --window was given (then 0 is refused, not the default)
  bool quiet = false;
  bool videos = true;        // overlay.mp4 and <id>_side.mp4
  int video_size = 1280;     // long side of overlay.mp4 at most (0: the video's size)
  bool skip_bad_images = false;  // an image of a folder that does not decode: frame invalid
  // A track needs its own box in at least this fraction of the frames (--min-track-frames).
  double min_track_frames = kMinTrackFrames;
  // The boxes are the hand tracker's (no --boxes): a plan left without tracks is the tracker's
  // failure (TooFewHands, in its words), not the boxes file's.
  bool boxes_detected = false;
  // Seconds spent before run_video on this run's behalf (the hand tracker, loading the
  // weights): counted in its end-to-end time and recorded per stage.
  double detect_seconds = 0, load_seconds = 0;
  bool force = false;        // run_video: replace a non-empty --out that holds no earlier run
  CameraInput camera;        // the camera's poses (default: none, the identity)
  nlohmann::json summary_extra;  // merged into summary.json (device, weights, ...)
  // Called after each network window with the frames done and the video's frames (the
  // library's progress report; the stderr line is separate and follows `quiet`).
  std::function<void(int64_t done, int64_t total)> on_progress;
};

struct StageTimes {
  double detect = 0, load = 0;  // before run_video (RunOptions::detect_seconds, load_seconds)
  double decode = 0, preprocess = 0, network = 0, uplift = 0, write = 0;
  // End to end, from the hand tracker's start (or the video's opening) to the last file; the
  // overlay is drawn beside the network, so the stages need not add up to it (0: their sum).
  double wall = 0;
};

// plan_video with the hand tracker's boxes (RunOptions::boxes_detected) when no track has
// enough of them: `haptic run` keeps the detection for the user to look at.
struct TooFewHands : InputError {
  using InputError::InputError;
};

struct RunResult {
  std::vector<TrackResult> tracks;
  std::vector<std::string> skipped;  // warnings: tracks left out and why
  int64_t frames = 0;
  int T = 0;       // frames per network window
  double fps = 0;  // the video's frame rate (0: unknown, write_outputs reads it from the video)
  CameraTrajectory camera;  // the world frame of every track (also in each TrackResult)
  StageTimes times;
};

// Checks every input before computing anything (so bad input leaves no output; an unwritable
// --out is found before the video is decoded), runs the network window by window while
// overlay.mp4 is drawn and encoded on a worker thread, lifts to camera space, writes the files
// (side views on worker threads) into a staging sibling of opts.out and swaps it in
// (host/run_folder.h). Progress on stderr for every stage unless quiet.
// `folder`: made by the caller before loading the model (so a bad --out is found at once);
// null: run_video makes it from opts.out and opts.force.
RunResult run_video(const RunOptions& opts, Network& net, const ManoModel& mano, RunOutputFolder* folder = nullptr);

// The same without writing files (tests, and callers that write elsewhere).
RunResult infer_video(const RunOptions& opts, Network& net, const ManoModel& mano);
// On a video the caller opened (frames in memory); opts.video only names it in messages.
RunResult infer_video(const RunOptions& opts, Network& net, const ManoModel& mano, VideoSource& video);
void write_outputs(const RunOptions& opts, const RunResult& r, const std::string& device,
                   const std::string& backend);

// summary.json of a run into `dir`: paths absolute (so `refine --run` works from anywhere),
// the options, T, the stage times and both speeds (end to end and the network's).
// `final_dir`: the folder `dir` becomes once committed; paths inside `dir` are recorded there.
void write_run_summary(const std::string& dir, const RunOptions& opts, const RunResult& r,
                       const std::string& device, const std::string& backend,
                       const std::string& final_dir = "");

// The last line of `haptic run` (and the demo): frames, tracks, the folder, the true end-to-end
// rate and each stage's seconds (detect, load, network with its rate, writing).
std::string run_summary_line(const RunResult& r, const std::string& dir, const std::string& device);

// ---- The stages ----

struct PreparedTrack {
  Track track;
  FilledTrack filled;
  CentreScale cs;
  std::vector<float> sides;
};

// Everything known about a video before its first frame is decoded.
struct VideoPlan {
  int width = 0, height = 0;
  int64_t frames = 0;
  double fps = 0;
  Intrinsics intr;
  int T = 0;
  std::vector<PreparedTrack> tracks;  // the clips of every window, in this order
  std::vector<Window> windows;
  std::vector<SlotRef> refs;          // where each frame's result comes from
  std::vector<std::string> skipped;   // tracks left out and why
  std::vector<std::string> warnings;  // tracks kept with a caution (tiny boxes)
  std::vector<int64_t> bad_frames;    // images skipped by --skip-bad-images (after decoding)
  CameraTrajectory camera;            // one pose per frame (resolve_camera)
};

// plan_video's rule on its own: unless some track of `bf` has its own box in at least
// opts.min_track_frames of the n frames, TooFewHands (opts.boxes_detected) or an InputError
// naming the boxes file. `haptic run` checks the tracker's boxes with it before loading weights.
void require_a_track(const RunOptions& opts, const BoxesFile& bf, int64_t n);

// Boxes whose longer side is below this many pixels get a warning: the crop blows them up to
// the network's 256 px over 8x.
constexpr int kTinyBoxSide = 32;

// Reads and checks the boxes against the opened video and the model (InputError naming the
// file and field), fills gaps, smooths the boxes, cuts the windows and resolves the camera's
// poses (opts.camera, see CameraInput), so a bad pose file is found before decoding. Warnings about skipped
// tracks go to stderr unless opts.quiet (they are in plan.skipped either way).
VideoPlan plan_video(const RunOptions& opts, const ModelConfig& c, const VideoSource& video);

// The plan's camera trajectory from opts.camera (CameraInput), checked against plan.frames.
CameraTrajectory resolve_camera(const RunOptions& opts, const VideoPlan& plan, const VideoSource& video);

constexpr size_t kImageFloats = size_t(3) * 256 * 256;

// One track's T frames of one window: crops and full frames, (T, 3, 256, 256) each.
struct ClipTensors {
  std::vector<float> img, orig_img;
};

// Decodes the video once, in order, and builds each window's clips as its frames arrive; a
// frame's tensors are dropped once no later window needs them.
class WindowProducer {
 public:
  // The crop of every track and the full frame of each side, for one frame.
  struct FrameTensors {
    std::vector<std::vector<float>> crop;  // per track
    std::vector<float> full[2];            // [right, left]
  };

  WindowProducer(const VideoPlan& plan, VideoSource& video, const std::string& video_path);
  // Called with each frame as it is decoded (8-bit RGB, shared: not to be modified), before
  // its tensors are made: the overlay takes its frames from here, so the video is decoded once.
  void on_frame(std::function<void(int64_t, const cv::Mat&)> f) { on_frame_ = std::move(f); }
  ~WindowProducer();
  size_t windows() const;
  // The clips of window w (one per plan track); windows must be asked for in order.
  // Adds to times.decode and times.preprocess.
  std::vector<ClipTensors> produce(size_t w, StageTimes& times);

 private:
  void decode_through(int64_t last, StageTimes& times);
  const VideoPlan& plan_;
  VideoSource& video_;
  std::string path_;
  std::map<int64_t, FrameTensors> cache_;
  std::function<void(int64_t, const cv::Mat&)> on_frame_;
  bool need_side_[2] = {false, false};
  size_t next_ = 0;
};

// What one window slot of one track gave.
struct SlotOut {
  float s = 0, ux = 0, uy = 0, depth = 0;
  std::vector<float> R, betas, vertices, joints;
};
using ClipOut = std::vector<SlotOut>;  // T slots

// The clips as one network window (B = clips.size(), all with T frames) and its outputs split
// per clip. The network must carry the hand model.
std::vector<ClipOut> run_clips(Network& net, const ManoModel& mano,
                               const std::vector<const ClipTensors*>& clips, int T);

// The uplift input of one track's window from its network outputs.
UpliftWindow uplift_window(const PreparedTrack& p, const Window& w, const ClipOut& out);

// outs[track][window] from run_clips, lifted to camera space: one result per plan track.
std::vector<TrackResult> assemble_tracks(const VideoPlan& plan,
                                         const std::vector<std::vector<ClipOut>>& outs,
                                         Uplift mode, const ManoModel& mano, const ModelConfig& c);

}  // namespace haptic
