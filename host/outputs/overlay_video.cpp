#include "host/outputs/overlay_video.h"

#include "host/outputs/rasterizer.h"
#include "host/outputs/text_fit.h"
#include "host/outputs/track_files.h"
#include "host/outputs/video_file.h"
#include "model/io/array.h"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <optional>

namespace haptic {

cv::Vec3f track_color(int index) {
  // Light blue (the HaMeR/HaPTIC renders' hand colour), then warm and cool alternatives that
  // stay distinct from it and from skin tones.
  static const cv::Vec3f palette[] = {
      {219, 189, 166}, {102, 178, 255}, {140, 220, 140}, {220, 140, 200}, {120, 220, 230},
  };
  constexpr int n = sizeof(palette) / sizeof(palette[0]);
  return palette[((index % n) + n) % n];
}

cv::Vec3f interpolated_color(int index) {
  return track_color(index) * 0.35f + cv::Vec3f(150, 150, 150) * 0.65f;
}

cv::Size overlay_size(int W, int H, int max_side) {
  const int long_side = std::max(W, H);
  if (max_side <= 0 || long_side <= max_side) return {W, H};
  const double s = double(max_side) / long_side;
  return {std::max(2, int(std::lround(W * s))), std::max(2, int(std::lround(H * s)))};
}

void draw_hands(Rasterizer& r, cv::Mat& bgr, const std::vector<OverlayHand>& hands, cv::Size video) {
  // Scaling an image by s maps pixel centre x to (x + 0.5) s - 0.5 (cv::resize's convention),
  // so the projection u = f X / Z + c becomes u' = s f X / Z + (c + 0.5) s - 0.5. The two
  // axes' factors differ only by the rounding of the scaled size; fx takes the x factor.
  const float sx = float(bgr.cols) / float(video.width), sy = float(bgr.rows) / float(video.height);
  r.clear();
  bool any_interpolated = false;
  for (const OverlayHand& h : hands) {
    const Projection proj{false, h.intr.fx * sx, (h.intr.cx + 0.5f) * sx - 0.5f, (h.intr.cy + 0.5f) * sy - 0.5f};
    r.draw_mesh(h.vertices, h.V, h.faces->data(), int64_t(h.faces->size() / 3), proj,
                h.interpolated ? interpolated_color(h.color_index) : track_color(h.color_index));
    any_interpolated = any_interpolated || h.interpolated;
  }
  r.composite(bgr, kOverlayAlpha);
  if (any_interpolated) {
    static const std::string kNote = "grey: no box in this frame (interpolated)";
    const int m = std::max(6, bgr.rows / 60);
    // Outline (3 px) then text; sized for the outline so both fit a narrow frame.
    const TextFit fit = fit_label(kNote, bgr.size(), {m, bgr.rows - m}, std::max(0.4, bgr.rows / 1000.0), 3);
    cv::putText(bgr, kNote, fit.origin, cv::FONT_HERSHEY_SIMPLEX, fit.scale, cv::Scalar(40, 40, 40), 3, cv::LINE_AA);
    cv::putText(bgr, kNote, fit.origin, cv::FONT_HERSHEY_SIMPLEX, fit.scale, cv::Scalar(235, 235, 235), 1,
                cv::LINE_AA);
  }
}

std::vector<OverlayHand> overlay_hands(const std::vector<TrackResult>& tracks, int t) {
  std::vector<OverlayHand> hands;
  for (size_t i = 0; i < tracks.size(); ++i) {
    const TrackResult& tr = tracks[i];
    if (t >= tr.frames || !tr.valid[size_t(t)]) continue;
    OverlayHand h;
    h.vertices = &tr.vertices[size_t(t) * tr.V * 3];
    h.V = tr.V;
    h.faces = &tr.faces;
    h.intr = tr.intr;
    h.color_index = int(i);
    h.interpolated = size_t(t) < tr.interpolated.size() && tr.interpolated[size_t(t)] != 0;
    hands.push_back(h);
  }
  return hands;
}

void draw_overlay_frame(cv::Mat& bgr, const std::vector<TrackResult>& tracks, int t) {
  Rasterizer r(bgr.cols, bgr.rows);
  draw_hands(r, bgr, overlay_hands(tracks, t), bgr.size());
}

int write_overlay_video(const std::string& path, const FrameSource& frames,
                        const std::vector<TrackResult>& tracks, float fps, int max_side) {
  int T = -1;
  for (const TrackResult& tr : tracks) {
    check_track_result(tr, path);
    if (T >= 0 && tr.frames != T)
      throw InputError(path + ": track '" + tr.id + "' has " + std::to_string(tr.frames) +
                       " frames, the first track " + std::to_string(T));
    T = tr.frames;
  }
  std::optional<Mp4Writer> writer;
  std::optional<Rasterizer> raster;
  cv::Size video_size, out_size;
  cv::Mat frame, small;
  int t = 0;
  while (frames(frame)) {
    if (T >= 0 && t >= T)
      throw InputError(path + ": the video has more frames than the tracks (" +
                       std::to_string(T) + ")");
    if (!writer) {
      video_size = frame.size();
      out_size = overlay_size(frame.cols, frame.rows, max_side);
      writer.emplace(path, out_size, fps);
      raster.emplace(out_size.width, out_size.height);
    }
    if (frame.type() != CV_8UC3 || frame.size() != video_size)
      throw InputError(path + ": frame " + std::to_string(t) + " is " + std::to_string(frame.cols) +
                       "x" + std::to_string(frame.rows) + " of type " + std::to_string(frame.type()) +
                       ", expected " + std::to_string(video_size.width) + "x" +
                       std::to_string(video_size.height) + " BGR like the first frame");
    cv::Mat& canvas = out_size == video_size ? frame : small;
    if (out_size != video_size) cv::resize(frame, small, out_size, 0, 0, cv::INTER_AREA);
    draw_hands(*raster, canvas, overlay_hands(tracks, t), video_size);
    writer->write(canvas);
    ++t;
  }
  if (!writer) throw InputError(path + ": the video gave no frames");
  if (T >= 0 && t != T)
    throw InputError(path + ": the video gave " + std::to_string(t) + " frames, the tracks have " +
                     std::to_string(T));
  writer->finish();
  return t;
}

}  // namespace haptic
