#include "host/outputs/side_view.h"

#include "host/camera/world_frame.h"
#include "host/outputs/overlay_video.h"
#include "host/outputs/track_files.h"
#include "host/outputs/video_file.h"
#include "model/io/array.h"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <optional>
#include <stdexcept>

namespace haptic {

void SideViewCamera::to_view(const float* p, float* out, int n) {
  for (int i = 0; i < n; ++i) {
    const float x = p[i * 3], y = p[i * 3 + 1], z = p[i * 3 + 2];
    out[i * 3] = z;
    out[i * 3 + 1] = y;
    out[i * 3 + 2] = -x;
  }
}

cv::Point2f SideViewCamera::project(const float* p) const {
  return {proj.f * p[2] + proj.cx, proj.f * p[1] + proj.cy};
}

SideViewCamera SideViewCamera::fit(const TrackResult& t, int width, int height, const std::vector<float>& extra) {
  float zl = INFINITY, zh = -INFINITY, yl = INFINITY, yh = -INFINITY;
  for (size_t i = 0; i + 2 < extra.size(); i += 3) {
    const float y = extra[i + 1], z = extra[i + 2];
    if (!std::isfinite(y) || !std::isfinite(z)) continue;
    zl = std::min(zl, z), zh = std::max(zh, z), yl = std::min(yl, y), yh = std::max(yh, y);
  }
  for (int f = 0; f < t.frames; ++f) {
    if (!t.valid[f]) continue;
    const float* v = &t.vertices[size_t(f) * t.V * 3];
    for (int i = 0; i < t.V; ++i) {
      const float y = v[i * 3 + 1], z = v[i * 3 + 2];
      if (!std::isfinite(y) || !std::isfinite(z)) continue;
      zl = std::min(zl, z), zh = std::max(zh, z), yl = std::min(yl, y), yh = std::max(yh, y);
    }
  }
  if (!(zl <= zh)) zl = 0.5f, zh = 1.5f, yl = -0.5f, yh = 0.5f;
  // A hand that barely moves still gets a view a little larger than itself.
  constexpr float kMinExtent = 0.1f;
  const float zc = 0.5f * (zl + zh), yc = 0.5f * (yl + yh);
  const float ez = std::max(zh - zl, kMinExtent), ey = std::max(yh - yl, kMinExtent);
  // 10% margin on each side; the bottom-left corner holds the axes hint.
  const float f = std::min(0.8f * width / ez, 0.8f * height / ey);
  SideViewCamera cam;
  cam.proj = {true, f, 0.5f * width - f * zc, 0.5f * height - f * yc};
  cam.z_lo = zc - 0.5f * width / f, cam.z_hi = zc + 0.5f * width / f;
  cam.y_lo = yc - 0.5f * height / f, cam.y_hi = yc + 0.5f * height / f;
  // Grid lines 1, 2 or 5 times a power of ten apart, about six across the longer side.
  const float target = std::max(cam.z_hi - cam.z_lo, cam.y_hi - cam.y_lo) / 6.f;
  const float p10 = std::pow(10.f, std::floor(std::log10(target)));
  cam.grid_step = p10 * (target / p10 < 1.5f ? 1.f : target / p10 < 3.5f ? 2.f : 5.f);
  return cam;
}

namespace {

const cv::Scalar kBackground(250, 250, 250), kGrid(222, 222, 222), kText(90, 90, 90),
    kTrajectory(0, 0, 255);

void draw_background(cv::Mat& img, const SideViewCamera& cam, int t) {
  img.setTo(kBackground);
  const float s = cam.grid_step;
  if (!(s > 0)) throw std::invalid_argument("side view: grid step " + std::to_string(s));
  for (float z = std::ceil(cam.z_lo / s) * s; z <= cam.z_hi; z += s) {
    const int u = int(std::lround(cam.proj.f * z + cam.proj.cx));
    cv::line(img, {u, 0}, {u, img.rows - 1}, kGrid, 1);
  }
  for (float y = std::ceil(cam.y_lo / s) * s; y <= cam.y_hi; y += s) {
    const int v = int(std::lround(cam.proj.f * y + cam.proj.cy));
    cv::line(img, {0, v}, {img.cols - 1, v}, kGrid, 1);
  }
  // Axes hint in the bottom-left corner: depth to the right, camera y down; the grid spacing
  // and the frame number at the top left.
  const double fs = std::max(0.35, img.rows / 900.0);
  const int L = std::max(24, img.rows / 10), m = std::max(8, img.rows / 40);
  const int text_h = int(std::ceil(22 * fs));
  const cv::Point o(m, img.rows - m - L / 2 - text_h);
  cv::arrowedLine(img, o, o + cv::Point(L, 0), kText, 1, cv::LINE_AA, 0, 0.2);
  cv::arrowedLine(img, o, o + cv::Point(0, L / 2), kText, 1, cv::LINE_AA, 0, 0.3);
  cv::putText(img, "z (depth)", o + cv::Point(L + 4, int(6 * fs)), cv::FONT_HERSHEY_SIMPLEX, fs,
              kText, 1, cv::LINE_AA);
  char label[64];
  std::snprintf(label, sizeof(label), "frame %d   grid %g cm", t, double(s) * 100.0);
  cv::putText(img, label, {m, m + text_h / 2 + 4}, cv::FONT_HERSHEY_SIMPLEX, fs, kText, 1, cv::LINE_AA);
  cv::putText(img, "y", o + cv::Point(int(6 * fs), L / 2 + int(4 * fs)), cv::FONT_HERSHEY_SIMPLEX,
              fs, kText, 1, cv::LINE_AA);
}

}  // namespace

cv::Mat render_side_frame(const TrackResult& tr, const SideViewCamera& cam, int t, int width,
                          int height, int track_index) {
  Rasterizer r(width, height);
  return render_side_frame(tr, cam, t, r, track_index);
}

cv::Mat render_side_frame(const TrackResult& tr, const SideViewCamera& cam, int t, Rasterizer& r,
                          int track_index) {
  const int width = r.width(), height = r.height();
  cv::Mat img(height, width, CV_8UC3);
  draw_background(img, cam, t);
  if (t < tr.frames && tr.valid[t]) {
    std::vector<float> view(size_t(tr.V) * 3);
    SideViewCamera::to_view(&tr.vertices[size_t(t) * tr.V * 3], view.data(), tr.V);
    r.clear();
    r.draw_mesh(view.data(), tr.V, tr.faces.data(), int64_t(tr.faces.size() / 3), cam.proj,
                track_color(track_index));
    r.composite(img, 1.f);
  }
  const int thick = std::max(2, height / 240);
  std::optional<cv::Point2f> prev;
  for (int f = 0; f <= t && f < tr.frames; ++f) {
    if (!tr.valid[f]) {
      prev.reset();
      continue;
    }
    const cv::Point2f p = cam.project(&tr.joints[size_t(f) * tr.K * 3]);
    // OpenCV draws anti-aliased lines at 1/16 pixel precision through the shift argument.
    const auto fixed = [](cv::Point2f q) { return cv::Point(int(std::lround(q.x * 16)), int(std::lround(q.y * 16))); };
    if (prev) cv::line(img, fixed(*prev), fixed(p), kTrajectory, thick, cv::LINE_AA, 4);
    if (f == t) cv::circle(img, fixed(p), (thick + 2) * 16, kTrajectory, cv::FILLED, cv::LINE_AA, 4);
    prev = p;
  }
  return img;
}

WorldSideView world_side_view(const TrackResult& tr) {
  WorldSideView w;
  w.view = tr;
  const Eigen::Matrix4d C0 = track_cam_T_world(tr, 0);
  w.view.cam_T_world.clear();
  const size_t V = size_t(tr.V), K = size_t(tr.K);
  for (int f = 0; f < tr.frames; ++f) {
    // Frame f's camera space -> world -> frame 0's camera space.
    const Eigen::Matrix4d Cf = track_cam_T_world(tr, f);
    const Eigen::Matrix4d to0 = C0 * invert_rigid(Cf);
    const Eigen::Matrix4d back = invert_rigid(to0);  // to_world applies the inverse of its pose
    to_world(back, &tr.vertices[f * V * 3], V, &w.view.vertices[f * V * 3]);
    to_world(back, &tr.joints[f * K * 3], K, &w.view.joints[f * K * 3]);
    const Eigen::Vector3d c = to0.topRightCorner<3, 1>();
    const Eigen::Vector3d d = to0.topLeftCorner<3, 3>() * Eigen::Vector3d(0, 0, 1);
    w.centres.insert(w.centres.end(), {float(c[0]), float(c[1]), float(c[2])});
    w.forward.insert(w.forward.end(), {float(d[0]), float(d[1]), float(d[2])});
  }
  return w;
}

cv::Mat render_world_side_frame(const WorldSideView& w, const SideViewCamera& cam, int t, Rasterizer& r,
                                int track_index) {
  cv::Mat img = render_side_frame(w.view, cam, t, r, track_index);
  const cv::Scalar kCamera(200, 110, 30);  // BGR blue
  const int thick = std::max(1, img.rows / 360);
  const auto fixed = [](cv::Point2f q) { return cv::Point(int(std::lround(q.x * 16)), int(std::lround(q.y * 16))); };
  for (int f = 1; f <= t && f < w.view.frames; ++f)
    cv::line(img, fixed(cam.project(&w.centres[size_t(f - 1) * 3])), fixed(cam.project(&w.centres[size_t(f) * 3])),
             kCamera, thick, cv::LINE_AA, 4);
  if (t < w.view.frames) {
    const float* c = &w.centres[size_t(t) * 3];
    // The arrow is a tenth of the view's height long in the world, whatever the scene's size.
    const float len = 0.1f * (cam.y_hi - cam.y_lo);
    const float tip[3] = {c[0] + len * w.forward[size_t(t) * 3], c[1] + len * w.forward[size_t(t) * 3 + 1],
                          c[2] + len * w.forward[size_t(t) * 3 + 2]};
    cv::arrowedLine(img, fixed(cam.project(c)), fixed(cam.project(tip)), kCamera, thick + 1, cv::LINE_AA, 4, 0.25);
    cv::circle(img, fixed(cam.project(c)), (thick + 3) * 16, kCamera, cv::FILLED, cv::LINE_AA, 4);
    const cv::Point2f at = cam.project(c);
    cv::putText(img, "camera", {int(at.x) + 8, int(at.y) - 8}, cv::FONT_HERSHEY_SIMPLEX,
                std::max(0.35, img.rows / 900.0), kCamera, 1, cv::LINE_AA);
  }
  return img;
}

void write_world_side_video(const std::string& path, const TrackResult& tr, int width, int height, float fps,
                            int track_index, const std::function<void(int)>& on_frame) {
  check_track_result(tr, path);
  if (tr.frames <= 0) throw InputError(path + ": track '" + tr.id + "' has no frames");
  const WorldSideView w = world_side_view(tr);
  Mp4Writer writer(path, {width, height}, fps);
  const SideViewCamera cam = SideViewCamera::fit(w.view, width, height, w.centres);
  Rasterizer raster(width, height);
  for (int t = 0; t < tr.frames; ++t) {
    writer.write(render_world_side_frame(w, cam, t, raster, track_index));
    if (on_frame) on_frame(t);
  }
  writer.finish();
}

void write_side_video(const std::string& path, const TrackResult& tr, int width, int height,
                      float fps, int track_index, const std::function<void(int)>& on_frame) {
  check_track_result(tr, path);
  if (tr.frames <= 0) throw InputError(path + ": track '" + tr.id + "' has no frames");
  Mp4Writer writer(path, {width, height}, fps);
  const SideViewCamera cam = SideViewCamera::fit(tr, width, height);
  Rasterizer raster(width, height);  // one for every frame: its buffers are 10 MB at 640x480
  for (int t = 0; t < tr.frames; ++t) {
    writer.write(render_side_frame(tr, cam, t, raster, track_index));
    if (on_frame) on_frame(t);
  }
  writer.finish();
}

}  // namespace haptic
