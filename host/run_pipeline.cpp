#include "host/run_pipeline.h"

#include "host/boxes_file.h"
#include "host/outputs/glb_writer.h"
#include "host/outputs/overlay_video.h"
#include "host/outputs/side_view.h"
#include "host/outputs/track_files.h"
#include "host/preprocess.h"
#include "host/progress.h"
#include "host/video_source.h"

#include <opencv2/imgproc.hpp>

#include <algorithm>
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

VideoPlan plan_video(const RunOptions& opts, const ModelConfig& c, const VideoSource& video) {
  VideoPlan p;
  p.width = video.width();
  p.height = video.height();
  p.frames = video.frames();
  p.fps = video.fps();
  const int64_t n = p.frames;
  BoxesFile bf = read_boxes_file(opts.boxes);
  check_boxes_against_video(bf, n, p.width, p.height, opts.boxes);
  p.intr = resolve_intrinsics(opts.intrinsics, bf.intrinsics, p.width, p.height);
  p.T = opts.window ? opts.window : c.dec.num_frames;
  if (p.T < 1 || p.T > c.dec.pos_table_len)
    throw InputError("--window " + std::to_string(p.T) + ": the model's frame table has " +
                     std::to_string(c.dec.pos_table_len) + " rows (1.." +
                     std::to_string(c.dec.pos_table_len) + ")");
  if (c.image_size != kCropSize)
    throw InputError("the weights expect " + std::to_string(c.image_size) +
                     " px images; the pipeline makes " + std::to_string(kCropSize));

  for (Track& t : bf.tracks) {
    std::string why;
    auto filled = fill_gaps(t.boxes, &why);
    if (!filled) {
      p.skipped.push_back("track '" + t.id + "' skipped: " + why);
      if (!opts.quiet) std::fprintf(stderr, "haptic: warning: %s\n", p.skipped.back().c_str());
      continue;
    }
    PreparedTrack pt;
    pt.track = std::move(t);
    pt.filled = std::move(*filled);
    pt.cs = smooth(centre_scale(pt.filled.boxes), opts.smoothing);
    pt.sides = crop_sides(pt.cs, opts.box_scale);
    p.tracks.push_back(std::move(pt));
  }
  if (p.tracks.empty())
    throw InputError(opts.boxes + ": no track has boxes in at least half of the " +
                     std::to_string(n) + " frames");
  p.windows = make_windows(n, p.T);
  p.refs = write_back(p.windows, n);
  return p;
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
    if (!video_.next(rgb)) throw InputError(path_ + ": ended before frame " + std::to_string(f));
    times.decode += since(t0);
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

std::vector<TrackResult> assemble_tracks(const VideoPlan& plan,
                                         const std::vector<std::vector<ClipOut>>& outs,
                                         Uplift mode, const ManoModel& mano, const ModelConfig& c) {
  const int64_t n = plan.frames;
  const int T = plan.T, J = c.dec.npose / 6;
  const auto& windows = plan.windows;
  if (outs.size() != plan.tracks.size()) throw std::logic_error("assemble_tracks: one output per track");
  std::vector<int64_t> faces(mano.faces.begin(), mano.faces.end());
  std::vector<TrackResult> results;
  for (size_t b = 0; b < plan.tracks.size(); ++b) {
    const PreparedTrack& p = plan.tracks[b];
    if (outs[b].size() != windows.size()) throw std::logic_error("assemble_tracks: one output per window");
    CameraSetup cam{plan.width, plan.height, plan.intr, p.track.left};
    std::vector<UpliftWindow> uw(windows.size());
    for (size_t w = 0; w < windows.size(); ++w) {
      uw[w].box_size = window_box_size(p.sides, windows[w].frames);
      for (int t = 0; t < T; ++t) {
        const SlotOut& s = outs[b][w][size_t(t)];
        const int64_t f = windows[w].frames[size_t(t)];
        uw[w].slots.push_back({s.s, s.ux, s.uy, s.depth, p.cs.centre[2 * f], p.cs.centre[2 * f + 1]});
      }
    }
    const auto tr = uplift(uw, mode, cam);

    TrackResult res;
    res.id = p.track.id;
    res.left = p.track.left;
    res.frames = int(n);
    res.V = mano.V;
    res.K = mano.num_out_joints();
    res.intr = plan.intr;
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
    results.push_back(std::move(res));
  }
  return results;
}

RunResult infer_video(const RunOptions& opts, Network& net, const ManoModel& mano) {
  RunResult r;
  VideoSource video(opts.video);
  const VideoPlan plan = plan_video(opts, net.config(), video);
  r.skipped = plan.skipped;
  WindowProducer producer(plan, video, opts.video);
  std::vector<std::vector<ClipOut>> outs(plan.tracks.size(), std::vector<ClipOut>(plan.windows.size()));
  Progress progress("haptic run", plan.frames, opts.quiet);
  for (size_t w = 0; w < plan.windows.size(); ++w) {
    const std::vector<ClipTensors> clips = producer.produce(w, r.times);
    std::vector<const ClipTensors*> ptrs;
    for (const auto& c : clips) ptrs.push_back(&c);
    auto t0 = Clock::now();
    std::vector<ClipOut> o = run_clips(net, mano, ptrs, plan.T);
    r.times.network += since(t0);
    for (size_t b = 0; b < o.size(); ++b) outs[b][w] = std::move(o[b]);
    const auto& frames = plan.windows[w].frames;
    progress.update(std::min<int64_t>(*std::max_element(frames.begin(), frames.end()) + 1, plan.frames));
  }
  progress.finish();

  auto t0 = Clock::now();
  r.tracks = assemble_tracks(plan, outs, opts.uplift, mano, net.config());
  r.times.uplift = since(t0);
  r.frames = plan.frames;
  r.fps = plan.fps;
  return r;
}

void write_outputs(const RunOptions& opts, const RunResult& r, const std::string& device,
                   const std::string& backend) {
  namespace fs = std::filesystem;
  auto t0 = Clock::now();
  std::error_code ec;
  fs::create_directories(opts.out, ec);
  if (!fs::is_directory(opts.out))
    throw InputError("--out " + opts.out + ": cannot create the output folder");
  // Opening the video counts its frames by decoding it, so it is opened only when its frames
  // (overlay) or its frame rate (not known from the inference) are needed.
  std::unique_ptr<VideoSource> video;
  if (opts.videos || r.fps <= 0) video = std::make_unique<VideoSource>(opts.video);
  const float fps = float(r.fps > 0 ? r.fps : video->fps());
  for (size_t i = 0; i < r.tracks.size(); ++i) {
    const TrackResult& t = r.tracks[i];
    const fs::path base = fs::path(opts.out) / t.id;
    write_track_npz(base.string() + ".npz", t);
    write_track_json(base.string() + ".json", t);
    write_track_glb(base.string() + ".glb", t, fps);
    if (opts.videos)
      write_side_video(base.string() + "_side.mp4", t, 640, 480, fps, int(i));
  }
  if (opts.videos) {
    cv::Mat rgb;
    FrameSource frames = [&](cv::Mat& bgr) {
      if (!video->next(rgb)) return false;
      cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
      return true;
    };
    write_overlay_video((fs::path(opts.out) / "overlay.mp4").string(), frames, r.tracks, fps);
  }
  const double write_s = since(t0);
  const double total = r.times.decode + r.times.preprocess + r.times.network + r.times.uplift + write_s;
  nlohmann::json s = opts.summary_extra;
  s["device"] = device;
  s["backend"] = backend;
  s["video"] = opts.video;
  s["boxes"] = opts.boxes;
  s["frames"] = r.frames;
  s["tracks"] = nlohmann::json::array();
  for (const auto& t : r.tracks) s["tracks"].push_back({{"id", t.id}, {"side", t.left ? "left" : "right"}});
  s["skipped"] = r.skipped;
  s["uplift"] = opts.uplift == Uplift::Haptic ? "haptic" : "weak2full";
  s["box_smoothing"] = opts.smoothing == BoxSmoothing::Official ? "official" : "none";
  s["box_scale"] = opts.box_scale;
  if (!r.tracks.empty()) {
    const Intrinsics& k = r.tracks[0].intr;
    s["intrinsics"] = {{"fx", k.fx}, {"fy", k.fy}, {"cx", k.cx}, {"cy", k.cy}};
  }
  s["seconds"] = {{"decode", r.times.decode}, {"preprocess", r.times.preprocess},
                  {"network", r.times.network}, {"uplift", r.times.uplift}, {"write", write_s},
                  {"total", total}};
  s["frames_per_second"] = total > 0 ? double(r.frames) / total : 0.0;
  s["network_frames_per_second"] = r.times.network > 0 ? double(r.frames) / r.times.network : 0.0;
  write_summary_json((fs::path(opts.out) / "summary.json").string(), s);
}

RunResult run_video(const RunOptions& opts, Network& net, const ManoModel& mano) {
  RunResult r = infer_video(opts, net, mano);
  write_outputs(opts, r, net.device_name(), opts.summary_extra.value("backend", ""));
  return r;
}

}  // namespace haptic
