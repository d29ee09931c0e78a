#pragma once
// The library's videos (a path or frames in memory) as the host's VideoSource, and the hand
// tracker over them.
#include "haptic_vk/api.h"

#include "host/detect/detect_inputs.h"
#include "host/detect/detect_video.h"
#include "host/video_source.h"

#include <functional>
#include <memory>
#include <string>

namespace haptic_vk::detail {

// What messages call a video given as frames.
inline constexpr const char* kFramesName = "frames";

// Opens the video afresh each call; the argument: skip bad images of a folder.
using VideoOpener = std::function<std::unique_ptr<haptic::VideoSource>(bool skip_bad_images)>;
VideoOpener file_opener(const std::string& path);
// InputError for a null pointer, a non-positive size or frame rate.
VideoOpener frames_opener(const Frames& f);

// The tracker's options checked as the program's option parser checks them.
haptic::detect::DetectCli detector_cli(const DetectOptions& o);

// The tracker over the whole video (as `haptic detect`, which never skips images), reporting
// stage "detect" to `progress`.
haptic::detect::DetectResult track_frames(const VideoOpener& open, const haptic::detect::DetectCli& cli,
                                          const ProgressFn& progress, haptic::detect::HandModels& models);

}  // namespace haptic_vk::detail
