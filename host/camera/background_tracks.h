#pragma once
// Corners of the static background followed from a reference frame into the next frames:
// Shi-Tomasi corners, pyramidal Lucas-Kanade with a forward-backward check, and the hands kept
// out (their boxes grown by a margin, in the reference and in the tracked frame alike: a hand
// that moves over the background would drag corners with it).
#include "host/boxes_file.h"

#include <opencv2/core.hpp>

#include <vector>

namespace haptic {

struct BackgroundTrackOptions {
  float box_margin = 0.1f;    // each box grown by this fraction of its width/height on every side
  int max_corners = 400;
  double min_distance = 8;    // pixels between corners, so they spread over the background
  double quality = 0.01;      // Shi-Tomasi: the weakest corner kept, relative to the strongest
  int lk_window = 21;         // pixels
  int lk_levels = 3;          // pyramid levels above the image: follows ~2^3 * 10 px per frame
  float fb_max_px = 0.5f;     // forward-backward disagreement above which a point is lost
};

struct BackgroundMatches {
  std::vector<int> ids;              // track ids
  std::vector<cv::Point2f> ref, cur;  // their pixels in the reference and in the tracked frame
};

class BackgroundTracker {
 public:
  explicit BackgroundTracker(const BackgroundTrackOptions& o) : o_(o) {}

  // 255 where the background may be tracked: the frame minus the grown boxes.
  cv::Mat background_mask(cv::Size size, const std::vector<Box>& boxes) const;

  bool has_reference() const { return !ref_gray_.empty(); }

  // The reference's points followed into `gray` (8-bit, the reference's size); `mask`: its
  // background_mask. Points that fail, disagree forward-backward, leave the frame or land in a
  // box are dropped.
  BackgroundMatches track(const cv::Mat& gray, const cv::Mat& mask) const;

  // Makes `gray` the reference, holding the kept tracks and new corners detected in `mask` away
  // from them (up to max_corners in all). Returns the new tracks (ids, pixels).
  BackgroundMatches set_reference(const cv::Mat& gray, const cv::Mat& mask, const std::vector<int>& ids,
                                  const std::vector<cv::Point2f>& pts);

  // The corners a fresh reference in `gray` would get (no state changes).
  std::vector<cv::Point2f> corners(const cv::Mat& gray, const cv::Mat& mask) const;

 private:
  std::vector<cv::Point2f> detect(const cv::Mat& gray, const cv::Mat& mask, int n) const;

  BackgroundTrackOptions o_;
  cv::Mat ref_gray_;
  std::vector<cv::Mat> ref_pyramid_;
  std::vector<int> ref_ids_;
  std::vector<cv::Point2f> ref_pts_;
  int next_id_ = 0;
};

}  // namespace haptic
