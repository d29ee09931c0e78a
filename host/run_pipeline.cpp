#include "host/run_pipeline.h"

#include "host/boxes_file.h"
#include "host/outputs/glb_writer.h"
#include "host/outputs/overlay_video.h"
#include "host/outputs/side_view.h"
#include "host/outputs/track_files.h"
#include "host/preprocess.h"
#include "host/progress.h"
#include "host/video_source.h"
#include "host/windows.h"

#include <opencv2/imgproc.hpp>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <map>

namespace haptic {

namespace {

using Clock = std::chrono::steady_clock;
double since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

struct PreparedTrack {
  Track track;
  FilledTrack filled;
  CentreScale cs;
  std::vector<float> sides;
};

// What one window slot of one track gave.
struct SlotOut {
  float s = 0, ux = 0, uy = 0, depth = 0;
  std::vector<float> R, betas, vertices, joints;
};

// The crop of every track and the full frame of each side, for one frame.
struct FrameTensors {
  std::vector<std::vector<float>> crop;  // per track
  std::vector<float> full[2];            // [right, left]
};

constexpr size_t kImage = size_t(3) * kCropSize * kCropSize;

}  // namespace

RunResult infer_video(const RunOptions& opts, Network& net, const ManoModel& mano) {
  RunResult r;
  VideoSource video(opts.video);
  const int W = video.width(), H = video.height();
  const int64_t n = video.frames();
  BoxesFile bf = read_boxes_file(opts.boxes);
  check_boxes_against_video(bf, n, W, H, opts.boxes);
  const Intrinsics intr = resolve_intrinsics(opts.intrinsics, bf.intrinsics, W, H);
  const ModelConfig& c = net.config();
  const int T = opts.window ? opts.window : c.dec.num_frames;
  if (T < 1 || T > c.dec.pos_table_len)
    throw InputError("--window " + std::to_string(T) + ": the model's frame table has " +
                     std::to_string(c.dec.pos_table_len) + " rows (1.." +
                     std::to_string(c.dec.pos_table_len) + ")");
  if (c.image_size != kCropSize)
    throw InputError("the weights expect " + std::to_string(c.image_size) +
                     " px images; the pipeline makes " + std::to_string(kCropSize));

  std::vector<PreparedTrack> tracks;
  for (Track& t : bf.tracks) {
    std::string why;
    auto filled = fill_gaps(t.boxes, &why);
    if (!filled) {
      r.skipped.push_back("track '" + t.id + "' skipped: " + why);
      if (!opts.quiet) std::fprintf(stderr, "haptic: warning: %s\n", r.skipped.back().c_str());
      continue;
    }
    PreparedTrack p;
    p.track = std::move(t);
    p.filled = std::move(*filled);
    p.cs = smooth(centre_scale(p.filled.boxes), opts.smoothing);
    p.sides = crop_sides(p.cs, opts.box_scale);
    tracks.push_back(std::move(p));
  }
  if (tracks.empty())
    throw InputError(opts.boxes + ": no track has boxes in at least half of the " +
                     std::to_string(n) + " frames");

  const int B = int(tracks.size());
  const auto windows = make_windows(n, T);
  const auto refs = write_back(windows, n);
  std::vector<std::vector<std::vector<SlotOut>>> outs(static_cast<size_t>(B));  // [track][window][slot]
  for (auto& o : outs) o.resize(windows.size());

  // Frames are decoded once, in order; each window's tensors are built as its frames arrive
  // and dropped once no later window needs them.
  std::map<int64_t, FrameTensors> cache;
  bool need_side[2] = {false, false};
  for (const auto& p : tracks) need_side[p.track.left ? 1 : 0] = true;
  Progress progress("haptic run", n, opts.quiet);
  cv::Mat rgb;
  const int J = c.dec.npose / 6;
  for (size_t w = 0; w < windows.size(); ++w) {
    const auto& frames = windows[w].frames;
    const int64_t last = *std::max_element(frames.begin(), frames.end());
    while (video.position() <= last) {
      auto t0 = Clock::now();
      const int64_t f = video.position();
      if (!video.next(rgb)) throw InputError(opts.video + ": ended before frame " + std::to_string(f));
      r.times.decode += since(t0);
      t0 = Clock::now();
      FrameTensors ft;
      ft.crop.resize(size_t(B));
      for (int b = 0; b < B; ++b) {
        const auto& p = tracks[size_t(b)];
        ft.crop[size_t(b)].resize(kImage);
        crop_tensor(rgb, p.cs.centre[2 * f], p.cs.centre[2 * f + 1], p.sides[size_t(f)],
                    p.track.left, ft.crop[size_t(b)].data());
      }
      for (int side = 0; side < 2; ++side)
        if (need_side[side]) {
          ft.full[side].resize(kImage);
          full_frame_tensor(rgb, side == 1, ft.full[side].data());
        }
      cache.emplace(f, std::move(ft));
      r.times.preprocess += since(t0);
    }

    auto t0 = Clock::now();
    WindowInput in;
    in.B = B;
    in.T = T;
    in.img.resize(size_t(B) * T * kImage);
    in.orig_img.resize(in.img.size());
    for (int b = 0; b < B; ++b)
      for (int t = 0; t < T; ++t) {
        const FrameTensors& ft = cache.at(frames[size_t(t)]);
        const size_t row = size_t(b) * T + t;
        std::copy(ft.crop[size_t(b)].begin(), ft.crop[size_t(b)].end(), in.img.begin() + row * kImage);
        const auto& full = ft.full[tracks[size_t(b)].track.left ? 1 : 0];
        std::copy(full.begin(), full.end(), in.orig_img.begin() + row * kImage);
      }
    r.times.preprocess += since(t0);
    t0 = Clock::now();
    const NetOutputs o = net.run(in, false);
    r.times.network += since(t0);
    if (o.pred_vertices.empty()) throw std::logic_error("run_video: the network has no hand model");
    const size_t V = size_t(mano.V), K = size_t(mano.num_out_joints()), nb = size_t(c.dec.nbetas);
    for (int b = 0; b < B; ++b) {
      auto& slots = outs[size_t(b)][w];
      slots.resize(size_t(T));
      for (int t = 0; t < T; ++t) {
        const size_t i = size_t(b) * T + t;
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
    const int64_t keep_from = w + 1 < windows.size() ? windows[w + 1].frames.front() : n;
    cache.erase(cache.begin(), cache.lower_bound(keep_from));
    progress.update(std::min<int64_t>(last + 1, n));
  }
  progress.finish();

  auto t0 = Clock::now();
  std::vector<int64_t> faces(mano.faces.begin(), mano.faces.end());
  for (int b = 0; b < B; ++b) {
    const PreparedTrack& p = tracks[size_t(b)];
    CameraSetup cam{W, H, intr, p.track.left};
    std::vector<UpliftWindow> uw(windows.size());
    for (size_t w = 0; w < windows.size(); ++w) {
      uw[w].box_size = window_box_size(p.sides, windows[w].frames);
      for (int t = 0; t < T; ++t) {
        const SlotOut& s = outs[size_t(b)][w][size_t(t)];
        const int64_t f = windows[w].frames[size_t(t)];
        uw[w].slots.push_back({s.s, s.ux, s.uy, s.depth, p.cs.centre[2 * f], p.cs.centre[2 * f + 1]});
      }
    }
    const auto tr = uplift(uw, opts.uplift, cam);

    TrackResult res;
    res.id = p.track.id;
    res.left = p.track.left;
    res.frames = int(n);
    res.V = mano.V;
    res.K = mano.num_out_joints();
    res.intr = intr;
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
      const SlotRef ref = refs[size_t(f)];
      const SlotOut& s = outs[size_t(b)][size_t(ref.window)][size_t(ref.slot)];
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
      project(&res.joints[size_t(f) * K * 3], K, intr, &res.keypoints_2d[size_t(f) * K * 2]);
    }
    r.tracks.push_back(std::move(res));
  }
  r.times.uplift = since(t0);
  r.frames = n;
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
  VideoSource video(opts.video);
  const float fps = float(video.fps());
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
      if (!video.next(rgb)) return false;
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
