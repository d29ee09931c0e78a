#include "host/run_pipeline.h"

#include "host/boxes_file.h"
#include "host/camera/world_frame.h"
#include "host/outputs/glb_writer.h"
#include "host/outputs/overlay_stream.h"
#include "host/outputs/overlay_video.h"
#include "host/outputs/side_view.h"
#include "host/outputs/track_files.h"
#include "host/preprocess.h"
#include "host/progress.h"
#include "host/run_folder.h"
#include "host/video_source.h"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <atomic>
#include <future>
#include <optional>
#include <set>
#include <thread>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <stdexcept>

namespace haptic {

namespace {

using Clock = std::chrono::steady_clock;
double since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

static_assert(kImageFloats == size_t(3) * kCropSize * kCropSize, "clip tensors hold pipeline crops");

}  // namespace

namespace {

// Frames the boxes file covers: a JSON track's entry count, a CSV track's last frame + 1.
int64_t boxes_frames(const BoxesFile& bf, std::string* which) {
  int64_t most = 0;
  for (size_t i = 0; i < bf.tracks.size(); ++i) {
    const Track& t = bf.tracks[i];
    const int64_t n = bf.csv ? (t.csv_rows.empty() ? 0 : t.csv_rows.back().frame + 1) : int64_t(t.boxes.size());
    if (n > most) {
      most = n;
      *which = bf.csv ? "track '" + t.id + "' (line " + std::to_string(t.csv_rows.back().line) + ")"
                      : "tracks[" + std::to_string(i) + "] ('" + t.id + "')";
    }
  }
  return most;
}

// No track has enough boxes: the boxes file's failure, or the hand tracker's, in its words
// (how many frames it found hands in), so the message names what the user can change.
[[noreturn]] void no_track_left(const RunOptions& opts, const BoxesFile& bf, int64_t n) {
  char need[96];
  if (opts.min_track_frames == kMinTrackFrames)
    std::snprintf(need, sizeof need, "at least half of the frames (--min-track-frames %g)", kMinTrackFrames);
  else
    std::snprintf(need, sizeof need, "at least %g%% of the frames (--min-track-frames %g)",
                  100 * opts.min_track_frames, opts.min_track_frames);
  if (!opts.boxes_detected)
    throw InputError(opts.boxes + ": no track has boxes in " + need + "; the video has " + std::to_string(n) +
                     " frames");
  std::vector<bool> any(size_t(n), false);
  std::string per;
  for (const Track& t : bf.tracks) {
    int64_t k = 0;
    for (size_t f = 0; f < t.boxes.size() && f < size_t(n); ++f)
      if (t.boxes[f]) any[f] = true, ++k;
    per += (per.empty() ? "" : ", ") + t.id + " " + std::to_string(k);
  }
  const int64_t found = std::count(any.begin(), any.end(), true);
  throw TooFewHands(opts.video + ": the hand tracker found hands in only " + std::to_string(found) + " of " +
                    std::to_string(n) + " frames (" + per + "); a track needs them in " + need);
}

}  // namespace

void require_a_track(const RunOptions& opts, const BoxesFile& bf, int64_t n) {
  for (const Track& t : bf.tracks)
    if (fill_gaps(t.boxes, nullptr, opts.min_track_frames)) return;
  no_track_left(opts, bf, n);
}

VideoPlan plan_video(const RunOptions& opts, const ModelConfig& c, const VideoSource& video) {
  VideoPlan p;
  p.width = video.width();
  p.height = video.height();
  p.frames = video.frames();
  p.fps = video.fps();
  const int64_t n = p.frames;
  BoxesFile bf = opts.boxes_text ? parse_boxes_json(*opts.boxes_text, opts.boxes) : read_boxes_file(opts.boxes);
  // A video that stops decoding before the frame count its container declares is damaged or
  // cut short: that, not the boxes file, is the problem when the boxes cover more frames than
  // decode (issue 15: a cut mp4 was blamed on the boxes).
  std::string which;
  const int64_t covered = boxes_frames(bf, &which);
  if (covered > n && video.declared_frames() > n)
    throw InputError(opts.video + ": decoding stopped at frame " + std::to_string(n) + " of the " +
                     std::to_string(video.declared_frames()) +
                     " frames its container declares (the file is damaged or cut short); " + opts.boxes +
                     " " + which + " covers " + std::to_string(covered) + " frames");
  check_boxes_against_video(bf, n, p.width, p.height, opts.boxes);
  p.intr = resolve_intrinsics(opts.intrinsics, bf.intrinsics, p.width, p.height);
  // T: the depth chain of the haptic uplift starts each window from the previous window's last
  // slot, so T = 1 would give every frame the first frame's depth.
  const int lo = opts.uplift == Uplift::Haptic ? 2 : 1, hi = c.dec.pos_table_len;
  p.T = opts.window || opts.window_given ? opts.window : c.dec.num_frames;
  if (p.T < lo || p.T > hi)
    throw InputError("--window " + std::to_string(p.T) + ": expected " + std::to_string(lo) + ".." +
                     std::to_string(hi) + " frames per window (the model's frame table has " +
                     std::to_string(hi) + " rows" +
                     (opts.uplift == Uplift::Haptic ? "; the haptic uplift chains depth across windows "
                                                      "and needs T >= 2, --uplift weak2full allows 1"
                                                    : "") +
                     ")");
  if (c.image_size != kCropSize)
    throw InputError("the weights expect " + std::to_string(c.image_size) +
                     " px images; the pipeline makes " + std::to_string(kCropSize));

  for (Track& t : bf.tracks) {
    std::string why;
    auto filled = fill_gaps(t.boxes, &why, opts.min_track_frames);
    if (!filled) {
      p.skipped.push_back("track '" + t.id + "' skipped: " + why);
      if (!opts.quiet) std::fprintf(stderr, "haptic: warning: %s\n", p.skipped.back().c_str());
      continue;
    }
    // Tiny boxes are blown up to the 256 px crop (a 16 px hand 16x): the network never saw
    // such blur in training, so the estimate there is poor.
    int64_t tiny = 0;
    float smallest = 1e30f;
    for (const auto& b : t.boxes)
      if (b) {
        const float side = std::max(b->x2 - b->x1, b->y2 - b->y1);
        smallest = std::min(smallest, side);
        tiny += side < kTinyBoxSide;
      }
    if (tiny) {
      char msg[256];
      std::snprintf(msg, sizeof msg,
                    "track '%s': %lld box(es) smaller than %d px (smallest %.3g px): the network sees "
                    "%d px crops, so these are blown up over %dx and their estimates are unreliable",
                    t.id.c_str(), (long long)tiny, kTinyBoxSide, double(smallest), kCropSize,
                    kCropSize / kTinyBoxSide);
      p.warnings.push_back(msg);
      if (!opts.quiet) std::fprintf(stderr, "haptic: warning: %s\n", msg);
    }
    PreparedTrack pt;
    pt.track = std::move(t);
    pt.filled = std::move(*filled);
    pt.cs = smooth(centre_scale(pt.filled.boxes), opts.smoothing);
    pt.sides = crop_sides(pt.cs, opts.box_scale);
    p.tracks.push_back(std::move(pt));
  }
  if (p.tracks.empty()) no_track_left(opts, bf, n);
  p.windows = make_windows(n, p.T);
  p.refs = write_back(p.windows, n);
  p.camera = resolve_camera(opts, p, video);
  return p;
}

CameraTrajectory resolve_camera(const RunOptions& opts, const VideoPlan& plan, const VideoSource& video) {
  const CameraInput& in = opts.camera;
  CameraTrajectory c;
  std::string where;
  if (in.provider) {
    c = in.provider(plan, opts);
    where = "camera trajectory (" + c.source + (c.file.empty() ? "" : ", " + c.file) + ")";
  } else if (!in.poses.empty()) {
    c = read_camera_poses(in.poses, {plan.frames, plan.fps, video.images()}, in.file);
    where = "--camera-poses " + in.poses;
  } else {
    return identity_trajectory(plan.frames);
  }
  check_camera_trajectory(c, plan.frames, where);
  if (!opts.quiet) {
    int64_t filled = 0;
    for (unsigned char x : c.filled) filled += x;
    if (filled)
      std::fprintf(stderr, "haptic: note: %s: %lld of %lld frames had no camera pose and were filled in "
                   "(slerp and linear between the nearest given poses; marked in summary.json)\n",
                   where.c_str(), (long long)filled, (long long)plan.frames);
  }
  return c;
}

WindowProducer::WindowProducer(const VideoPlan& plan, VideoSource& video, const std::string& video_path)
    : plan_(plan), video_(video), path_(video_path) {
  for (const auto& t : plan_.tracks) need_side_[t.track.left ? 1 : 0] = true;
}

WindowProducer::~WindowProducer() = default;

size_t WindowProducer::windows() const { return plan_.windows.size(); }

void WindowProducer::decode_through(int64_t last, StageTimes& times) {
  const size_t B = plan_.tracks.size();
  cv::Mat rgb;
  while (video_.position() <= last) {
    auto t0 = Clock::now();
    const int64_t f = video_.position();
    if (!video_.next(rgb))
      throw InputError(path_ + ": decoding stopped at frame " + std::to_string(f) + " of " +
                       std::to_string(plan_.frames));
    times.decode += since(t0);
    if (on_frame_) on_frame_(f, rgb);
    t0 = Clock::now();
    FrameTensors ft;
    ft.crop.resize(B);
    for (size_t b = 0; b < B; ++b) {
      const auto& p = plan_.tracks[b];
      ft.crop[b].resize(kImageFloats);
      crop_tensor(rgb, p.cs.centre[2 * f], p.cs.centre[2 * f + 1], p.sides[size_t(f)], p.track.left,
                  ft.crop[b].data());
    }
    for (int side = 0; side < 2; ++side)
      if (need_side_[side]) {
        ft.full[side].resize(kImageFloats);
        full_frame_tensor(rgb, side == 1, ft.full[side].data());
      }
    cache_.emplace(f, std::move(ft));
    times.preprocess += since(t0);
  }
}

std::vector<ClipTensors> WindowProducer::produce(size_t w, StageTimes& times) {
  if (w != next_ || w >= plan_.windows.size())
    throw std::logic_error("WindowProducer: windows are produced once each, in order");
  ++next_;
  const auto& frames = plan_.windows[w].frames;
  decode_through(*std::max_element(frames.begin(), frames.end()), times);

  auto t0 = Clock::now();
  const size_t B = plan_.tracks.size(), T = frames.size();
  std::vector<ClipTensors> clips(B);
  for (size_t b = 0; b < B; ++b) {
    ClipTensors& c = clips[b];
    c.img.resize(T * kImageFloats);
    c.orig_img.resize(c.img.size());
    const int side = plan_.tracks[b].track.left ? 1 : 0;
    for (size_t t = 0; t < T; ++t) {
      const FrameTensors& ft = cache_.at(frames[t]);
      std::copy(ft.crop[b].begin(), ft.crop[b].end(), c.img.begin() + t * kImageFloats);
      std::copy(ft.full[side].begin(), ft.full[side].end(), c.orig_img.begin() + t * kImageFloats);
    }
  }
  const int64_t keep_from = w + 1 < plan_.windows.size() ? plan_.windows[w + 1].frames.front() : plan_.frames;
  cache_.erase(cache_.begin(), cache_.lower_bound(keep_from));
  times.preprocess += since(t0);
  return clips;
}

std::vector<ClipOut> run_clips(Network& net, const ManoModel& mano,
                               const std::vector<const ClipTensors*>& clips, int T) {
  const ModelConfig& c = net.config();
  const size_t per_clip = size_t(T) * kImageFloats;
  WindowInput in;
  in.B = int(clips.size());
  in.T = T;
  in.img.resize(clips.size() * per_clip);
  in.orig_img.resize(in.img.size());
  for (size_t b = 0; b < clips.size(); ++b) {
    if (clips[b]->img.size() != per_clip || clips[b]->orig_img.size() != per_clip)
      throw std::logic_error("run_clips: a clip does not hold T frames");
    std::copy(clips[b]->img.begin(), clips[b]->img.end(), in.img.begin() + b * per_clip);
    std::copy(clips[b]->orig_img.begin(), clips[b]->orig_img.end(), in.orig_img.begin() + b * per_clip);
  }
  const NetOutputs o = net.run(in, false);
  if (o.pred_vertices.empty()) throw std::logic_error("run_video: the network has no hand model");
  const int J = c.dec.npose / 6;
  const size_t V = size_t(mano.V), K = size_t(mano.num_out_joints()), nb = size_t(c.dec.nbetas);
  std::vector<ClipOut> outs(clips.size());
  for (size_t b = 0; b < clips.size(); ++b) {
    auto& slots = outs[b];
    slots.resize(size_t(T));
    for (int t = 0; t < T; ++t) {
      const size_t i = b * size_t(T) + size_t(t);
      SlotOut& s = slots[size_t(t)];
      s.s = o.pred_cam[i * 3];
      s.ux = o.pred_cam[i * 3 + 1];
      s.uy = o.pred_cam[i * 3 + 2];
      s.depth = o.pred_depth[i * size_t(c.dec.aux_dim)];
      s.R.resize(size_t(J) * 9);
      std::copy_n(o.global_orient.begin() + i * 9, 9, s.R.begin());
      std::copy_n(o.hand_pose.begin() + i * size_t(J - 1) * 9, size_t(J - 1) * 9, s.R.begin() + 9);
      s.betas.assign(o.betas.begin() + i * nb, o.betas.begin() + (i + 1) * nb);
      s.vertices.assign(o.pred_vertices.begin() + i * V * 3, o.pred_vertices.begin() + (i + 1) * V * 3);
      s.joints.assign(o.pred_keypoints_3d.begin() + i * K * 3, o.pred_keypoints_3d.begin() + (i + 1) * K * 3);
    }
  }
  return outs;
}

UpliftWindow uplift_window(const PreparedTrack& p, const Window& w, const ClipOut& out) {
  UpliftWindow uw;
  uw.box_size = window_box_size(p.sides, w.frames);
  for (size_t t = 0; t < w.frames.size(); ++t) {
    const SlotOut& s = out[t];
    const int64_t f = w.frames[t];
    uw.slots.push_back({s.s, s.ux, s.uy, s.depth, p.cs.centre[2 * f], p.cs.centre[2 * f + 1]});
  }
  return uw;
}

std::vector<TrackResult> assemble_tracks(const VideoPlan& plan,
                                         const std::vector<std::vector<ClipOut>>& outs,
                                         Uplift mode, const ManoModel& mano, const ModelConfig& c) {
  const int64_t n = plan.frames;
  const int J = c.dec.npose / 6;
  const auto& windows = plan.windows;
  if (outs.size() != plan.tracks.size()) throw std::logic_error("assemble_tracks: one output per track");
  std::vector<int64_t> faces(mano.faces.begin(), mano.faces.end());
  std::vector<TrackResult> results;
  for (size_t b = 0; b < plan.tracks.size(); ++b) {
    const PreparedTrack& p = plan.tracks[b];
    if (outs[b].size() != windows.size()) throw std::logic_error("assemble_tracks: one output per window");
    CameraSetup cam{plan.width, plan.height, plan.intr, p.track.left};
    std::vector<UpliftWindow> uw(windows.size());
    for (size_t w = 0; w < windows.size(); ++w) uw[w] = uplift_window(p, windows[w], outs[b][w]);
    const auto tr = uplift(uw, mode, cam);

    TrackResult res;
    res.id = p.track.id;
    res.left = p.track.left;
    res.frames = int(n);
    res.V = mano.V;
    res.K = mano.num_out_joints();
    res.intr = plan.intr;
    res.cam_T_world = flatten_poses(plan.camera);
    res.camera_source = plan.camera.source;
    res.faces = faces_for_side(faces, p.track.left);
    const size_t V = size_t(res.V), K = size_t(res.K);
    res.valid.assign(size_t(n), 1);
    res.interpolated.resize(size_t(n));
    res.boxes.resize(size_t(n) * 4);
    res.global_orient.resize(size_t(n) * 9);
    res.hand_pose.resize(size_t(n) * (J - 1) * 9);
    res.betas.resize(size_t(n) * c.dec.nbetas);
    res.pred_cam.resize(size_t(n) * 3);
    res.depth.resize(size_t(n));
    res.transl.resize(size_t(n) * 3);
    res.vertices.resize(size_t(n) * V * 3);
    res.joints.resize(size_t(n) * K * 3);
    res.keypoints_2d.resize(size_t(n) * K * 2);
    for (int64_t f = 0; f < n; ++f) {
      const SlotRef ref = plan.refs[size_t(f)];
      const SlotOut& s = outs[b][size_t(ref.window)][size_t(ref.slot)];
      const Vec3& t = tr[size_t(ref.window)][size_t(ref.slot)];
      const Box& bx = p.filled.boxes[size_t(f)];
      res.interpolated[size_t(f)] = p.filled.valid[size_t(f)] ? 0 : 1;
      const float box[4] = {bx.x1, bx.y1, bx.x2, bx.y2};
      std::copy_n(box, 4, res.boxes.begin() + f * 4);
      std::copy_n(s.R.begin(), 9, res.global_orient.begin() + f * 9);
      std::copy(s.R.begin() + 9, s.R.end(), res.hand_pose.begin() + f * (J - 1) * 9);
      std::copy(s.betas.begin(), s.betas.end(), res.betas.begin() + f * c.dec.nbetas);
      const float cam3[3] = {s.s, s.ux, s.uy};
      std::copy_n(cam3, 3, res.pred_cam.begin() + f * 3);
      res.depth[size_t(f)] = t[2];
      const float zero[3] = {0, 0, 0};
      to_camera(zero, 1, t, p.track.left, &res.transl[size_t(f) * 3]);
      to_camera(s.vertices.data(), V, t, p.track.left, &res.vertices[size_t(f) * V * 3]);
      to_camera(s.joints.data(), K, t, p.track.left, &res.joints[size_t(f) * K * 3]);
      project(&res.joints[size_t(f) * K * 3], K, plan.intr, &res.keypoints_2d[size_t(f) * K * 2]);
    }
    // A frame whose image did not decode (skipped with --skip-bad-images) has no result.
    for (int64_t f : plan.bad_frames) res.valid[size_t(f)] = 0;
    results.push_back(std::move(res));
  }
  return results;
}

namespace {

// Lifts each window's results as soon as the window is done and hands every frame whose result
// is then final to the overlay, so overlay.mp4 is drawn while the network runs. The same
// arithmetic as assemble_tracks (UpliftChain is what uplift() runs), so the same meshes.
class OverlayFeeder {
 public:
  OverlayFeeder(const VideoPlan& plan, Uplift mode, const ManoModel& mano, OverlayStream& out)
      : plan_(plan), mano_(mano), out_(out) {
    for (const auto& p : plan.tracks)
      chains_.emplace_back(mode, CameraSetup{plan.width, plan.height, plan.intr, p.track.left});
  }

  // outs[track] of window w; windows in order.
  void window_done(size_t w, const std::vector<ClipOut>& outs, const VideoSource& video) {
    const size_t B = plan_.tracks.size();
    std::vector<std::vector<Vec3>> tr(B);
    for (size_t b = 0; b < B; ++b) tr[b] = chains_[b].next(uplift_window(plan_.tracks[b], plan_.windows[w], outs[b]));
    const size_t V = size_t(mano_.V);
    for (int64_t f : plan_.windows[w].frames) {
      const SlotRef ref = plan_.refs[size_t(f)];
      if (size_t(ref.window) != w || given_.count(f)) continue;
      given_.insert(f);
      std::vector<std::vector<float>> verts(B);
      std::vector<uint8_t> interp(B, 0);
      if (!video.is_bad(f))
        for (size_t b = 0; b < B; ++b) {
          const PreparedTrack& p = plan_.tracks[b];
          verts[b].resize(V * 3);
          to_camera(outs[b][size_t(ref.slot)].vertices.data(), V, tr[b][size_t(ref.slot)], p.track.left,
                    verts[b].data());
          interp[b] = p.filled.valid[size_t(f)] ? 0 : 1;
        }
      out_.add_result(f, std::move(verts), std::move(interp));
    }
  }

 private:
  const VideoPlan& plan_;
  const ManoModel& mano_;
  OverlayStream& out_;
  std::vector<UpliftChain> chains_;
  std::set<int64_t> given_;
};

// Decodes, runs the network window by window and lifts: the core of infer_video and
// run_video. `overlay` (optional) gets every frame and its result as they come.
RunResult infer_planned(const RunOptions& opts, Network& net, const ManoModel& mano, VideoSource& video,
                        VideoPlan& plan, OverlayStream* overlay) {
  RunResult r;
  r.skipped = plan.skipped;
  WindowProducer producer(plan, video, opts.video);
  std::optional<OverlayFeeder> feeder;
  if (overlay) {
    producer.on_frame([overlay](int64_t f, const cv::Mat& rgb) { overlay->add_frame(f, rgb); });
    feeder.emplace(plan, opts.uplift, mano, *overlay);
  }
  std::vector<std::vector<ClipOut>> outs(plan.tracks.size(), std::vector<ClipOut>(plan.windows.size()));
  Progress progress("haptic run: network", plan.frames, opts.quiet);
  for (size_t w = 0; w < plan.windows.size(); ++w) {
    const std::vector<ClipTensors> clips = producer.produce(w, r.times);
    std::vector<const ClipTensors*> ptrs;
    for (const auto& c : clips) ptrs.push_back(&c);
    auto t0 = Clock::now();
    std::vector<ClipOut> o = run_clips(net, mano, ptrs, plan.T);
    r.times.network += since(t0);
    if (feeder) feeder->window_done(w, o, video);
    for (size_t b = 0; b < o.size(); ++b) outs[b][w] = std::move(o[b]);
    const auto& frames = plan.windows[w].frames;
    const int64_t done = std::min<int64_t>(*std::max_element(frames.begin(), frames.end()) + 1, plan.frames);
    progress.update(done);
    if (opts.on_progress) opts.on_progress(done, plan.frames);
  }
  progress.finish();
  for (const auto& [f, why] : video.bad_frames()) {
    plan.bad_frames.push_back(f);
    r.skipped.push_back("frame " + std::to_string(f) + " skipped: " + why);
    if (!opts.quiet) std::fprintf(stderr, "haptic: warning: %s\n", r.skipped.back().c_str());
  }
  for (const auto& w : plan.warnings) r.skipped.push_back(w);

  auto t0 = Clock::now();
  r.tracks = assemble_tracks(plan, outs, opts.uplift, mano, net.config());
  r.times.uplift = since(t0);
  r.frames = plan.frames;
  r.fps = plan.fps;
  r.T = plan.T;
  r.camera = plan.camera;
  return r;
}

std::string absolute_path(const std::string& p) {
  if (p.empty()) return p;
  std::error_code ec;
  const auto a = std::filesystem::absolute(p, ec);
  return ec ? p : a.lexically_normal().string();
}

// npz, json, glb of every track (this thread) and the side views (one worker thread each),
// with one progress line over the side views' frames and `overlay`'s frames still to draw.
void write_track_files(const std::string& dir, const RunOptions& opts, const RunResult& r, float fps,
                       OverlayStream* overlay) {
  namespace fs = std::filesystem;
  std::atomic<int64_t> side_done{0};
  std::vector<std::future<void>> sides;
  // A moving camera gets the world-frame side view too; a still one would repeat the camera
  // view (its world is the camera frame up to one fixed rigid transform).
  const bool world_view = !r.camera.cam_T_world.empty() && camera_moves(r.camera);
  if (opts.videos)
    for (size_t i = 0; i < r.tracks.size(); ++i) {
      sides.push_back(std::async(std::launch::async, [&, i] {
        const TrackResult& t = r.tracks[i];
        write_side_video((fs::path(dir) / t.id).string() + "_side.mp4", t, 640, 480, fps, int(i),
                         [&](int) { side_done.fetch_add(1); });
      }));
      if (world_view)
        sides.push_back(std::async(std::launch::async, [&, i] {
          const TrackResult& t = r.tracks[i];
          write_world_side_video((fs::path(dir) / t.id).string() + "_world_side.mp4", t, 640, 480, fps, int(i),
                                 [&](int) { side_done.fetch_add(1); });
        }));
    }
  for (const TrackResult& t : r.tracks) {
    const fs::path base = fs::path(dir) / t.id;
    write_track_npz(base.string() + ".npz", t);
    write_track_json(base.string() + ".json", t);
    write_track_glb(base.string() + ".glb", t, fps);
  }
  const int64_t overlay_left = overlay ? overlay->frames() - overlay->frames_written() : 0;
  const int64_t overlay_start = overlay ? overlay->frames_written() : 0;
  const int64_t total = overlay_left + int64_t(sides.size()) * r.frames;
  Progress progress("haptic run: writing videos", total, opts.quiet || total == 0);
  const auto done = [&] {
    return side_done.load() + (overlay ? overlay->frames_written() - overlay_start : 0);
  };
  for (auto& f : sides) {
    while (f.wait_for(std::chrono::milliseconds(200)) != std::future_status::ready) progress.update(done());
    f.get();
  }
  if (overlay) {
    while (!overlay->stopped()) {
      progress.update(done());
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    overlay->finish();
  }
  progress.finish();
}

}  // namespace

RunResult infer_video(const RunOptions& opts, Network& net, const ManoModel& mano) {
  VideoSource video(opts.video, opts.skip_bad_images);
  return infer_video(opts, net, mano, video);
}

RunResult infer_video(const RunOptions& opts, Network& net, const ManoModel& mano, VideoSource& video) {
  VideoPlan plan = plan_video(opts, net.config(), video);
  return infer_planned(opts, net, mano, video, plan, nullptr);
}

namespace {

void write_summary_with(const std::string& dir, const RunOptions& opts, const RunResult& r, const StageTimes& tm,
                        const std::string& device, const std::string& backend, const std::string& final_dir) {
  namespace fs = std::filesystem;
  // Paths inside the folder being written are recorded where they will be once it is in place.
  const std::string here = absolute_path(dir) + "/";
  const auto recorded = [&](const std::string& p) {
    const std::string a = absolute_path(p);
    if (!final_dir.empty() && a.compare(0, here.size(), here) == 0) return final_dir + "/" + a.substr(here.size());
    return a;
  };
  const double total = tm.wall > 0 ? tm.wall
                                   : tm.detect + tm.load + tm.decode + tm.preprocess + tm.network + tm.uplift + tm.write;
  nlohmann::json s = opts.summary_extra;
  s["device"] = device;
  s["backend"] = backend;
  s["video"] = recorded(opts.video);
  s["boxes"] = recorded(opts.boxes);
  if (s.contains("weights") && s["weights"].is_object() && s["weights"].contains("path"))
    s["weights"]["path"] = recorded(s["weights"]["path"].get<std::string>());
  if (s.contains("hand_model") && s["hand_model"].is_string() && fs::exists(s["hand_model"].get<std::string>()))
    s["hand_model"] = recorded(s["hand_model"].get<std::string>());
  s["frames"] = r.frames;
  s["window"] = r.T;
  s["tracks"] = nlohmann::json::array();
  for (const auto& t : r.tracks) {
    int64_t interpolated = 0;
    for (uint8_t v : t.interpolated) interpolated += v;
    s["tracks"].push_back({{"id", t.id}, {"side", t.left ? "left" : "right"}, {"interpolated_frames", interpolated}});
  }
  s["skipped"] = r.skipped;
  s["uplift"] = opts.uplift == Uplift::Haptic ? "haptic" : "weak2full";
  s["box_smoothing"] = opts.smoothing == BoxSmoothing::Official ? "official" : "none";
  s["box_scale"] = opts.box_scale;
  s["video_size"] = opts.videos ? nlohmann::json(opts.video_size) : nlohmann::json();
  if (!r.tracks.empty()) {
    const Intrinsics& k = r.tracks[0].intr;
    s["intrinsics"] = {{"fx", k.fx}, {"fy", k.fy}, {"cx", k.cx}, {"cy", k.cy}};
  }
  {
    // The world frame (issue 18): where the poses came from, and per frame how each was known.
    const CameraTrajectory& c = r.camera;
    s["camera"] = {{"source", c.cam_T_world.empty() ? "identity" : c.source},
                   {"file", c.file.empty() ? nlohmann::json() : nlohmann::json(recorded(c.file))},
                   {"translation_known", c.translation_known},
                   {"units", "metres"},
                   {"moves", !c.cam_T_world.empty() && camera_moves(c)},
                   {"filled_frames", std::count(c.filled.begin(), c.filled.end(), 1)},
                   {"support", c.support},
                   {"filled", std::vector<int>(c.filled.begin(), c.filled.end())}};
  }
  // total: the whole command's time from the tracker's start (detect and load included), so
  // frames_per_second is what the user waits for; the overlay is drawn beside the network, so
  // the stages need not add up to it.
  s["seconds"] = {{"detect", tm.detect}, {"load", tm.load}, {"decode", tm.decode}, {"preprocess", tm.preprocess},
                  {"network", tm.network}, {"uplift", tm.uplift}, {"write", tm.write}, {"total", total}};
  s["frames_per_second"] = total > 0 ? double(r.frames) / total : 0.0;
  s["network_frames_per_second"] = tm.network > 0 ? double(r.frames) / tm.network : 0.0;
  s["detect_frames_per_second"] = tm.detect > 0 ? nlohmann::json(double(r.frames) / tm.detect) : nlohmann::json();
  write_summary_json((fs::path(dir) / "summary.json").string(), s);
}

}  // namespace

void write_run_summary(const std::string& dir, const RunOptions& opts, const RunResult& r,
                       const std::string& device, const std::string& backend, const std::string& final_dir) {
  write_summary_with(dir, opts, r, r.times, device, backend, final_dir);
}

void write_outputs(const RunOptions& opts, const RunResult& r0, const std::string& device,
                   const std::string& backend) {
  namespace fs = std::filesystem;
  auto t0 = Clock::now();
  std::error_code ec;
  fs::create_directories(opts.out, ec);
  if (!fs::is_directory(opts.out))
    throw InputError("--out " + opts.out + ": cannot create the output folder" +
                     (ec ? " (" + ec.message() + ")" : std::string()));
  // Opening the video counts its frames by decoding it, so it is opened only when its frames
  // (overlay) or its frame rate (not known from the inference) are needed.
  std::unique_ptr<VideoSource> video;
  if (opts.videos || r0.fps <= 0) video = std::make_unique<VideoSource>(opts.video, opts.skip_bad_images);
  const float fps = float(r0.fps > 0 ? r0.fps : video->fps());
  write_track_files(opts.out, opts, r0, fps, nullptr);
  if (opts.videos) {
    cv::Mat rgb;
    FrameSource frames = [&](cv::Mat& bgr) {
      if (!video->next(rgb)) return false;
      cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
      return true;
    };
    write_overlay_video((fs::path(opts.out) / "overlay.mp4").string(), frames, r0.tracks, fps, opts.video_size);
  }
  StageTimes times = r0.times;
  times.write = since(t0);
  write_summary_with(opts.out, opts, r0, times, device, backend,
                     opts.final_out.empty() ? "" : absolute_path(opts.final_out));
}

std::string run_summary_line(const RunResult& r, const std::string& dir, const std::string& device) {
  const StageTimes& t = r.times;
  const double n = double(r.frames);
  char detect[64] = "";
  if (t.detect > 0) std::snprintf(detect, sizeof detect, "detect %.1f s, ", t.detect);
  char line[1024];
  std::snprintf(line, sizeof line,
                "haptic run: %lld frames, %zu track(s) -> %s: %.2f frames/s end to end (%.1f s: %sload %.1f s, "
                "network %.1f s = %.2f frames/s on %s, writing %.1f s)",
                (long long)r.frames, r.tracks.size(), dir.c_str(), t.wall > 0 ? n / t.wall : 0.0, t.wall, detect,
                t.load, t.network, t.network > 0 ? n / t.network : 0.0, device.c_str(), t.write);
  return line;
}

RunResult run_video(const RunOptions& opts, Network& net, const ManoModel& mano, RunOutputFolder* given) {
  const auto t_start = Clock::now();
  // Everything about the output folder is checked before the first frame is decoded.
  std::optional<RunOutputFolder> own;
  if (!given) own.emplace(opts.out, opts.force);
  RunOutputFolder& folder = given ? *given : *own;
  const std::string dir = folder.staging();
  auto t0 = Clock::now();
  VideoSource video(opts.video, opts.skip_bad_images);
  const double open_s = since(t0);
  VideoPlan plan = plan_video(opts, net.config(), video);
  std::unique_ptr<OverlayStream> overlay;
  if (opts.videos) {
    std::vector<OverlayTrack> ot;
    std::vector<int64_t> faces(mano.faces.begin(), mano.faces.end());
    for (const auto& p : plan.tracks) ot.push_back({faces_for_side(faces, p.track.left), plan.intr, mano.V});
    overlay = std::make_unique<OverlayStream>((std::filesystem::path(dir) / "overlay.mp4").string(), plan.width,
                                              plan.height, plan.frames, plan.fps, opts.video_size, std::move(ot));
  }
  RunResult r = infer_planned(opts, net, mano, video, plan, overlay.get());
  r.times.decode += open_s;  // opening counts the frames by decoding the video once
  t0 = Clock::now();
  write_track_files(dir, opts, r, float(r.fps), overlay.get());
  r.times.write = since(t0);
  r.times.detect = opts.detect_seconds;
  r.times.load = opts.load_seconds;
  r.times.wall = since(t_start) + opts.detect_seconds + opts.load_seconds;
  write_run_summary(dir, opts, r, net.device_name(), opts.summary_extra.value("backend", ""), folder.final_dir());
  folder.commit();
  return r;
}

}  // namespace haptic
