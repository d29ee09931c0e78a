#include "host/camera/camera_motion.h"

#include <cstdio>

namespace haptic {

std::vector<std::vector<Box>> plan_boxes_per_frame(const VideoPlan& plan) {
  std::vector<std::vector<Box>> out(size_t(std::max<int64_t>(plan.frames, 0)));
  for (const PreparedTrack& p : plan.tracks)
    for (size_t f = 0; f < p.filled.boxes.size() && f < out.size(); ++f) out[f].push_back(p.filled.boxes[f]);
  return out;
}

std::function<CameraTrajectory(const VideoPlan&, const RunOptions&)> estimated_camera_provider(
    RotationEstimateOptions ro) {
  return [ro](const VideoPlan& plan, const RunOptions& opts) {
    if (!opts.quiet)
      std::fprintf(stderr, "haptic: estimating the camera's rotation from the background of %lld frames\n",
                   (long long)plan.frames);
    RotationEstimate e = estimate_camera_rotation_report(opts.video, plan.intr, plan_boxes_per_frame(plan), ro);
    if (!opts.quiet) {
      for (const std::string& w : e.warnings) std::fprintf(stderr, "haptic: warning: %s\n", w.c_str());
      std::fprintf(stderr, "haptic: note: the camera's rotation is estimated, its translation is not "
                   "(world_* outputs place the camera at the origin of every frame)\n");
    }
    return std::move(e.trajectory);
  };
}

}  // namespace haptic
