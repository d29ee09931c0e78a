#include "host/detect/detect_video.h"

#include "host/detect/detect_drawing.h"
#include "host/detect/hand_sides.h"
#include "host/progress.h"
#include "host/video_source.h"
#include "model/io/array.h"

#include <chrono>
#include <filesystem>

namespace haptic::detect {

DetectResult detect_video(const std::string& video, const std::string& out_dir, HandModels& models,
                          const DetectOptions& opt) {
  namespace fs = std::filesystem;
  VideoSource src(video);
  std::error_code ec;
  fs::create_directories(out_dir, ec);
  if (!fs::is_directory(out_dir)) throw InputError("--out " + out_dir + ": cannot create the output folder");

  DetectResult res;
  HandTracker tracker(models, opt.tracker);
  Progress progress("detect", src.frames(), opt.quiet);
  const auto t0 = std::chrono::steady_clock::now();
  cv::Mat rgb;
  while (src.next(rgb)) {  // VideoSource gives RGB, as the models want
    FrameHands f = tracker.process(rgb);
    res.palm_frames += f.palm_ran;
    res.hand_frames += static_cast<int64_t>(f.hands.size());
    f.palms.clear();  // not needed afterwards; a long video would keep them all
    res.per_frame.push_back(std::move(f));
    progress.update(static_cast<int64_t>(res.per_frame.size()));
  }
  progress.finish();
  res.track_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  res.frames = static_cast<int64_t>(res.per_frame.size());
  if (res.frames == 0) throw InputError(video + ": the video has no frames");

  const auto sides = assign_sides(res.per_frame);
  res.tracks = static_cast<int>(sides.size());
  res.sides = side_tracks(res.per_frame, sides);
  write_detect_files(out_dir, res.sides);
  if (opt.video) {
    src.restart();
    write_detect_video((fs::path(out_dir) / "detect.mp4").string(),
                       [&](cv::Mat& frame) { return src.next(frame); }, res.per_frame, sides, src.fps());
  }
  return res;
}

}  // namespace haptic::detect
