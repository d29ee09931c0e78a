#include "host/detect/detect_video.h"

#include "host/detect/detect_drawing.h"
#include "host/detect/hand_sides.h"
#include "host/progress.h"
#include "host/video_source.h"
#include "model/io/array.h"

#include <algorithm>
#include <chrono>
#include <deque>
#include <stdexcept>
#include <filesystem>

namespace haptic::detect {

DetectResult track_video(VideoSource& src, HandModels& models, const DetectOptions& opt,
                         const std::function<void(int64_t, int64_t)>& on_frame) {
  DetectResult res;
  HandTracker tracker(models, opt.tracker);
  Progress progress("detect", src.frames(), opt.quiet);
  const auto t0 = std::chrono::steady_clock::now();
  const int batch = std::max(1, opt.palm_batch > 0 ? opt.palm_batch : models.preferred_palm_batch());
  constexpr size_t kPalmFloats = size_t(kPalmInput) * kPalmInput * 3;
  std::deque<cv::Mat> ahead;         // frames read, not yet tracked
  std::vector<PalmRaw> palms;        // palm outputs of the first palms.size() of them
  std::vector<Letterbox> pads;
  std::vector<float> inputs;
  size_t used = 0;                   // of palms, consumed
  cv::Mat rgb;
  bool more = true;
  while (true) {
    if (ahead.empty()) {
      // VideoSource gives RGB, as the models want.
      for (int k = 0; k < (tracker.wants_palm() ? batch : 1) && more; ++k)
        if ((more = src.next(rgb))) ahead.push_back(rgb.clone());
      if (ahead.empty()) break;
      palms.clear(), pads.clear(), used = 0;
      if (ahead.size() > 1) {  // one palm call for all of them
        inputs.resize(ahead.size() * kPalmFloats);
        for (size_t i = 0; i < ahead.size(); ++i)
          pads.push_back(palm_tensor(ahead[i], inputs.data() + i * kPalmFloats));
        palms = models.palm(inputs, static_cast<int>(ahead.size()));
        if (palms.size() != ahead.size())
          throw std::runtime_error("palm model returned " + std::to_string(palms.size()) + " results for " +
                                   std::to_string(ahead.size()) + " images");
      }
    }
    PalmAhead pa;
    if (used < palms.size()) pa = {&palms[used], pads[used]};
    ++used;
    FrameHands f = tracker.process(ahead.front(), pa);
    ahead.pop_front();
    res.palm_frames += f.palm_ran;
    res.hand_frames += static_cast<int64_t>(f.hands.size());
    f.palms.clear();  // not needed afterwards; a long video would keep them all
    res.per_frame.push_back(std::move(f));
    progress.update(static_cast<int64_t>(res.per_frame.size()));
    if (on_frame) on_frame(static_cast<int64_t>(res.per_frame.size()), src.frames());
  }
  progress.finish();
  res.track_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  res.frames = static_cast<int64_t>(res.per_frame.size());
  if (res.frames == 0) throw InputError(src.path() + ": the video has no frames");
  res.side_of = assign_sides(res.per_frame);
  res.tracks = static_cast<int>(res.side_of.size());
  res.sides = side_tracks(res.per_frame, res.side_of);
  return res;
}

DetectResult detect_video(const std::string& video, const std::string& out_dir, HandModels& models,
                          const DetectOptions& opt) {
  namespace fs = std::filesystem;
  VideoSource src(video);
  std::error_code ec;
  fs::create_directories(out_dir, ec);
  if (!fs::is_directory(out_dir))
    throw InputError("--out " + out_dir + ": cannot create the output folder" +
                     (ec ? " (" + ec.message() + ")" : std::string()));
  DetectResult res = track_video(src, models, opt);
  const auto t0 = std::chrono::steady_clock::now();
  const auto& sides = res.side_of;
  write_detect_files(out_dir, res.sides);
  if (opt.video) {
    src.restart();
    // Decoding again, drawing and encoding cost as much as the tracking on a large video.
    Progress progress("detect: writing detect.mp4", res.frames, opt.quiet);
    write_detect_video((fs::path(out_dir) / "detect.mp4").string(),
                       [&](cv::Mat& frame) { return src.next(frame); }, res.per_frame, sides, src.fps(),
                       opt.video_size, [&](int64_t done) { progress.update(done); });
    progress.finish();
  }
  res.write_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  return res;
}

}  // namespace haptic::detect
