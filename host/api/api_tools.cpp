// The library's free functions: `haptic devices`, `haptic mano`, `haptic detect` and
// `haptic eval` without their files.
#include "api_arrays.h"
#include "api_errors.h"
#include "api_video.h"
#include "haptic_vk/api.h"

#include "engine/context.h"
#include "host/backend_choice.h"
#include "host/detect/detect_outputs.h"
#include "host/mano_layer.h"
#include "host/metrics/eval_report.h"

namespace haptic_vk {

namespace {

std::string checked_backend(const std::string& b) {
  if (b != "auto" && b != "vulkan" && b != "cpu") throw InputError("--backend " + b + ": expected auto, vulkan or cpu");
  return b;
}

}  // namespace

std::vector<Device> devices(int device) {
  return detail::guarded([&] {
    const std::vector<hvk::DeviceInfo> devs = hvk::Context::list_devices();
    hvk::ContextOptions o;
    if (device >= 0) o.device_index = uint32_t(device);
    const uint32_t chosen = devs.empty() ? 0 : hvk::Context::choose_device(devs, o);
    std::vector<Device> out;
    for (const hvk::DeviceInfo& d : devs) {
      Device x;
      x.index = d.index;
      x.name = d.name;
      x.type = d.type;
      x.driver = d.driver;
      x.api_major = VK_API_VERSION_MAJOR(d.api_version);
      x.api_minor = VK_API_VERSION_MINOR(d.api_version);
      x.api_patch = VK_API_VERSION_PATCH(d.api_version);
      x.storage_16bit = d.storage_16bit;
      x.shader_float16 = d.shader_float16;
      x.cooperative_matrix = d.cooperative_matrix;
      x.coop_matmul_f16 = d.coop_matmul_f16;
      x.subgroup_size = d.subgroup_size;
      x.max_shared_memory = d.max_shared_memory;
      x.max_workgroup_invocations = d.max_workgroup_invocations;
      x.device_local_bytes = d.device_local_bytes;
      x.host_bytes = d.host_bytes;
      x.max_storage_buffer_range = d.max_storage_buffer_range;
      x.timestamps = d.timestamps;
      x.chosen = d.index == chosen;
      out.push_back(std::move(x));
    }
    return out;
  });
}

Arrays mano(const std::string& mano_file, const ArrayView& global_orient, const ArrayView& hand_pose,
            const ArrayView& betas, const std::string& backend) {
  return detail::guarded([&] {
    std::string chosen = checked_backend(backend);
    const haptic::ManoModel model = haptic::load_mano(mano_file);
    haptic::ArrayMap in;
    in["global_orient"] = detail::from_view(global_orient, "mano: global_orient");
    in["hand_pose"] = detail::from_view(hand_pose, "mano: hand_pose");
    in["betas"] = detail::from_view(betas, "mano: betas");
    const haptic::ManoInputs x = haptic::mano_inputs(model, in, "mano inputs");
    haptic::resolve_backend(chosen, -1, true);
    return detail::to_api(haptic::run_mano_layer(model, x, chosen));
  });
}

namespace {

Detection detect_with(const detail::VideoOpener& open, const DetectOptions& o, const std::string& backend,
                      int device) {
  const haptic::detect::DetectCli cli = detail::detector_cli(o);
  std::string chosen = checked_backend(backend);
  haptic::resolve_backend(chosen, device, true);
  auto models = haptic::detect::make_detector(cli, chosen, device);
  const haptic::detect::DetectResult r = detail::track_frames(open, cli, o.progress, *models);
  Detection d;
  d.boxes_json = haptic::detect::boxes_json(r.sides).dump() + "\n";
  d.keypoints_json = haptic::detect::keypoints_json(r.sides).dump() + "\n";
  d.frames = r.frames;
  d.palm_frames = r.palm_frames;
  d.hand_frames = r.hand_frames;
  d.tracks = r.tracks;
  return d;
}

}  // namespace

Detection detect(const std::string& video, const DetectOptions& o, const std::string& backend, int device) {
  return detail::guarded([&] { return detect_with(detail::file_opener(video), o, backend, device); });
}

Detection detect(const Frames& video, const DetectOptions& o, const std::string& backend, int device) {
  return detail::guarded([&] { return detect_with(detail::frames_opener(video), o, backend, device); });
}

std::string evaluate(const std::string& pred, const std::string& gt, int64_t clip, const std::string& units) {
  return detail::guarded([&] {
    return haptic::metrics::eval_json(haptic::metrics::evaluate_files(pred, gt, clip, units)).dump(2) + "\n";
  });
}

}  // namespace haptic_vk
