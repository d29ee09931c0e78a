#pragma once
// `overlay.mp4` (SPEC §5): every valid track's mesh drawn over the video's frames, with one
// depth test shared by all hands, smooth Lambert shading and a per-track colour.
#include "host/outputs/rasterizer.h"
#include "host/outputs/track_result.h"

#include <opencv2/core.hpp>

#include <functional>
#include <string>
#include <vector>

namespace haptic {

// Gives the next frame (BGR, CV_8UC3, every frame the same size) or returns false at the end.
using FrameSource = std::function<bool(cv::Mat& bgr)>;

// The colour (BGR, 0..255) of track number `index` in the overlay and side views.
cv::Vec3f track_color(int index);

// Opacity of the meshes over the frame.
constexpr float kOverlayAlpha = 0.85f;

// The overlay is drawn and encoded at a bounded size by default: at 4K the rasteriser and the
// encoder cost several times the network on the CPU path (issue 15: 301 of 344 s), and a
// 1280 px overlay shows the fit as well. 0: the video's own size.
constexpr int kDefaultOverlaySide = 1280;

// The overlay's size for a W x H video: W x H when max_side is 0 or not below the long side,
// else scaled so that the long side is max_side (each side at least 2).
cv::Size overlay_size(int W, int H, int max_side);

// One hand of one frame as the overlay draws it.
struct OverlayHand {
  const float* vertices = nullptr;  // V x 3, camera space
  int V = 0;
  const std::vector<int64_t>* faces = nullptr;
  Intrinsics intr;                  // of the full-size video
  int color_index = 0;
  // The frame had no box (gap filled by interpolation): drawn greyed, with a label, so a guess
  // does not look like an observation.
  bool interpolated = false;
};

// The colour an interpolated frame's hand is drawn in: the track's colour washed out to grey.
cv::Vec3f interpolated_color(int index);

// Draws the hands onto `bgr` (CV_8UC3, the video's size or overlay_size of it: the
// projection is scaled to bgr's size) with one depth test; `r` is a scratch rasteriser of
// bgr's size.
void draw_hands(Rasterizer& r, cv::Mat& bgr, const std::vector<OverlayHand>& hands, cv::Size video_size);

// The hands of frame `t` of every track that has a result there; tracks[i] gets colour i.
std::vector<OverlayHand> overlay_hands(const std::vector<TrackResult>& tracks, int t);

// Draws frame `t` of every track that has a result there onto `bgr` (the video's size), each
// with its own intrinsics; tracks[i] gets track_color(i).
void draw_overlay_frame(cv::Mat& bgr, const std::vector<TrackResult>& tracks, int t);

// Streams every frame from `frames` (the video's size), scales it to overlay_size(max_side),
// draws the meshes on it and writes the video. The source must give exactly as many frames as
// each track has (InputError naming `path` otherwise, with nothing written). Returns the number
// of frames written.
int write_overlay_video(const std::string& path, const FrameSource& frames,
                        const std::vector<TrackResult>& tracks, float fps,
                        int max_side = kDefaultOverlaySide);

}  // namespace haptic
