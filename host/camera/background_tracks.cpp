#include "host/camera/background_tracks.h"

#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

#include <algorithm>
#include <cmath>

namespace haptic {

cv::Mat BackgroundTracker::background_mask(cv::Size size, const std::vector<Box>& boxes) const {
  cv::Mat mask(size, CV_8U, cv::Scalar(255));
  for (const Box& b : boxes) {
    const float mx = o_.box_margin * (b.x2 - b.x1), my = o_.box_margin * (b.y2 - b.y1);
    const int x1 = std::max(0, int(std::floor(b.x1 - mx))), y1 = std::max(0, int(std::floor(b.y1 - my)));
    const int x2 = std::min(size.width - 1, int(std::ceil(b.x2 + mx)));
    const int y2 = std::min(size.height - 1, int(std::ceil(b.y2 + my)));
    if (x2 >= x1 && y2 >= y1) mask(cv::Rect(x1, y1, x2 - x1 + 1, y2 - y1 + 1)).setTo(0);
  }
  return mask;
}

std::vector<cv::Point2f> BackgroundTracker::corners(const cv::Mat& gray, const cv::Mat& mask) const {
  return detect(gray, mask, o_.max_corners);
}

std::vector<cv::Point2f> BackgroundTracker::detect(const cv::Mat& gray, const cv::Mat& mask, int n) const {
  std::vector<cv::Point2f> pts;
  cv::goodFeaturesToTrack(gray, pts, n, o_.quality, o_.min_distance, mask);
  // Sub-pixel corners: LK follows them from a better start, and the first observation of each
  // track is as precise as the tracked ones.
  if (pts.empty()) return pts;
  cv::cornerSubPix(gray, pts, cv::Size(4, 4), cv::Size(-1, -1),
                   cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 20, 0.03));
  // The refinement can move a corner at the mask's edge into it (a hand's outline is a corner).
  std::vector<cv::Point2f> kept;
  for (const cv::Point2f& p : pts) {
    const int x = int(std::lround(p.x)), y = int(std::lround(p.y));
    if (x >= 0 && y >= 0 && x < gray.cols && y < gray.rows && mask.at<unsigned char>(y, x)) kept.push_back(p);
  }
  return kept;
}

BackgroundMatches BackgroundTracker::track(const cv::Mat& gray, const cv::Mat& mask) const {
  BackgroundMatches m;
  if (ref_pts_.empty()) return m;
  const cv::Size win(o_.lk_window, o_.lk_window);
  const cv::TermCriteria term(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 30, 0.01);
  std::vector<cv::Mat> pyr;
  cv::buildOpticalFlowPyramid(gray, pyr, win, o_.lk_levels);
  std::vector<cv::Point2f> fwd, back;
  std::vector<unsigned char> st1, st2;
  std::vector<float> err;
  cv::calcOpticalFlowPyrLK(ref_pyramid_, pyr, ref_pts_, fwd, st1, err, win, o_.lk_levels, term);
  back = ref_pts_;
  cv::calcOpticalFlowPyrLK(pyr, ref_pyramid_, fwd, back, st2, err, win, o_.lk_levels, term,
                           cv::OPTFLOW_USE_INITIAL_FLOW);
  const float fb2 = o_.fb_max_px * o_.fb_max_px;
  for (size_t i = 0; i < ref_pts_.size(); ++i) {
    if (!st1[i] || !st2[i]) continue;
    const cv::Point2f d = back[i] - ref_pts_[i];
    if (d.dot(d) > fb2) continue;
    const int x = int(std::lround(fwd[i].x)), y = int(std::lround(fwd[i].y));
    if (x < 0 || y < 0 || x >= gray.cols || y >= gray.rows || !mask.at<unsigned char>(y, x)) continue;
    m.ids.push_back(ref_ids_[i]);
    m.ref.push_back(ref_pts_[i]);
    m.cur.push_back(fwd[i]);
  }
  return m;
}

BackgroundMatches BackgroundTracker::set_reference(const cv::Mat& gray, const cv::Mat& mask,
                                                   const std::vector<int>& ids,
                                                   const std::vector<cv::Point2f>& pts) {
  ref_gray_ = gray.clone();
  ref_pyramid_.clear();
  cv::buildOpticalFlowPyramid(ref_gray_, ref_pyramid_, cv::Size(o_.lk_window, o_.lk_window), o_.lk_levels);
  ref_ids_ = ids;
  ref_pts_ = pts;
  BackgroundMatches added;
  const int room = o_.max_corners - int(pts.size());
  if (room <= 0) return added;
  // New corners only where the kept tracks leave room (min_distance around each).
  cv::Mat free = mask.clone();
  for (const cv::Point2f& p : pts) cv::circle(free, p, int(std::ceil(o_.min_distance)), cv::Scalar(0), -1);
  for (const cv::Point2f& p : detect(ref_gray_, free, room)) {
    added.ids.push_back(next_id_);
    added.cur.push_back(p);
    ref_ids_.push_back(next_id_++);
    ref_pts_.push_back(p);
  }
  return added;
}

}  // namespace haptic
