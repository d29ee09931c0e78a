#include "host/outputs/overlay_video.h"

#include "host/outputs/rasterizer.h"
#include "host/outputs/track_files.h"
#include "host/outputs/video_file.h"
#include "model/io/array.h"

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

namespace {

void draw_tracks(Rasterizer& r, const std::vector<TrackResult>& tracks, int t) {
  r.clear();
  for (size_t i = 0; i < tracks.size(); ++i) {
    const TrackResult& tr = tracks[i];
    if (t >= tr.frames || !tr.valid[t]) continue;
    const Projection proj{false, tr.intr.fx, tr.intr.cx, tr.intr.cy};
    r.draw_mesh(&tr.vertices[size_t(t) * tr.V * 3], tr.V, tr.faces.data(),
                int64_t(tr.faces.size() / 3), proj, track_color(int(i)));
  }
}

}  // namespace

void draw_overlay_frame(cv::Mat& bgr, const std::vector<TrackResult>& tracks, int t) {
  Rasterizer r(bgr.cols, bgr.rows);
  draw_tracks(r, tracks, t);
  r.composite(bgr, kOverlayAlpha);
}

int write_overlay_video(const std::string& path, const FrameSource& frames,
                        const std::vector<TrackResult>& tracks, float fps) {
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
  cv::Mat frame;
  int t = 0;
  while (frames(frame)) {
    if (T >= 0 && t >= T)
      throw InputError(path + ": the video has more frames than the tracks (" +
                       std::to_string(T) + ")");
    if (!writer) {
      writer.emplace(path, frame.size(), fps);
      raster.emplace(frame.cols, frame.rows);
    }
    if (frame.type() != CV_8UC3 || frame.size() != cv::Size(raster->width(), raster->height()))
      throw InputError(path + ": frame " + std::to_string(t) + " is " + std::to_string(frame.cols) +
                       "x" + std::to_string(frame.rows) + " of type " + std::to_string(frame.type()) +
                       ", expected " + std::to_string(raster->width()) + "x" +
                       std::to_string(raster->height()) + " BGR like the first frame");
    draw_tracks(*raster, tracks, t);
    raster->composite(frame, kOverlayAlpha);
    writer->write(frame);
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
