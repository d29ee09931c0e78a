#pragma once
// `overlay.mp4` (SPEC §5): every valid track's mesh drawn over the video's frames, with one
// depth test shared by all hands, smooth Lambert shading and a per-track colour.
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

// Draws frame `t` of every track that has a result there onto `bgr`, each with its own
// intrinsics; tracks[i] gets track_color(i).
void draw_overlay_frame(cv::Mat& bgr, const std::vector<TrackResult>& tracks, int t);

// Streams every frame from `frames`, draws the meshes on it and writes the video. The source
// must give exactly as many frames as each track has (InputError naming `path` otherwise,
// with nothing written). Returns the number of frames written.
int write_overlay_video(const std::string& path, const FrameSource& frames,
                        const std::vector<TrackResult>& tracks, float fps);

}  // namespace haptic
