#pragma once
// detect.mp4: each frame with every hand's landmark box, its 21-keypoint skeleton (the OpenPose
// bones 0-1-2-3-4, 0-5-6-7-8, 0-9-10-11-12, 0-13-14-15-16, 0-17-18-19-20) and a label
// "#<track id> <output track>" (right, left, right_1, ...); right hands in one colour, left in
// another.
#include "host/detect/hand_sides.h"
#include "host/detect/hand_tracker.h"

#include <opencv2/core.hpp>

#include <functional>
#include <map>
#include <string>
#include <vector>

namespace haptic::detect {

// The bones as pairs of landmark indices.
const std::vector<std::pair<int, int>>& hand_bones();

// Draws frame `hands` onto `bgr` (CV_8UC3): the video's size, or `video` scaled to bgr's size
// (the hands' pixels are scaled with it; an empty `video`: bgr's own size). Labels are kept
// inside the frame.
void draw_detect_frame(cv::Mat& bgr, const FrameHands& hands, const std::map<int, TrackSide>& sides,
                       cv::Size video = {});

// Streams frames (RGB, CV_8UC3, as VideoSource gives them) from `next_rgb`, scales each to
// overlay_size(max_side) (the overlay's rule: long side at most max_side, 0 the video's own),
// draws frames[t] on frame t and writes `path` (whole or not at all). The source must give
// exactly frames.size() frames (InputError naming `path` otherwise). `on_frame` (optional):
// frames written so far. Returns the frames written.
int write_detect_video(const std::string& path, const std::function<bool(cv::Mat& rgb)>& next_rgb,
                       const std::vector<FrameHands>& frames, const std::map<int, TrackSide>& sides,
                       double fps, int max_side = 1280, const std::function<void(int64_t)>& on_frame = {});

}  // namespace haptic::detect
