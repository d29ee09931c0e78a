#include "engine/device_profile.h"

#include "engine/context.h"

#include <cstdlib>
#include <sstream>

namespace hvk {

DeviceProfile DeviceProfile::parse(const char* profile, const char* disable) {
  DeviceProfile p;
  const std::string prof = profile ? profile : "";
  if (prof == "gpu")
    p.gpu = true;
  else if (!prof.empty() && prof != "native")
    throw Error("HAPTIC_VK_PROFILE='" + prof + "' is not a profile; expected gpu or native");
  std::stringstream ss(disable ? disable : "");
  for (std::string f; std::getline(ss, f, ',');) {
    if (f.empty()) continue;
    if (f == "all")
      p.no_f16 = p.no_coop = p.no_subgroup = p.no_texels = true;
    else if (f == "f16")
      p.no_f16 = true;
    else if (f == "coop")
      p.no_coop = true;
    else if (f == "subgroup")
      p.no_subgroup = true;
    else if (f == "texels")
      p.no_texels = true;
    else
      throw Error("HAPTIC_VK_DISABLE='" + std::string(disable) + "': '" + f +
                  "' is not a feature; expected a comma-separated list of f16, coop, subgroup, "
                  "texels, or all");
  }
  return p;
}

DeviceProfile DeviceProfile::from_env() {
  return parse(std::getenv("HAPTIC_VK_PROFILE"), std::getenv("HAPTIC_VK_DISABLE"));
}

std::string DeviceProfile::describe() const {
  std::string s = gpu ? "gpu" : "native", off;
  for (auto [flag, name] : {std::pair{no_f16, "f16"}, {no_coop, "coop"}, {no_subgroup, "subgroup"},
                            {no_texels, "texels"}})
    if (flag) off += (off.empty() ? "" : ", ") + std::string(name);
  return off.empty() ? s : s + "; off: " + off;
}

void apply_profile(const DeviceProfile& p, DeviceInfo& d) {
  d.cpu_kernels = d.type == "cpu" && !p.gpu;
  d.profile = p.describe();
  if (p.no_f16) d.storage_16bit = d.shader_float16 = false;
  if (p.no_f16 || p.no_coop) d.coop_matmul_f16 = false;
  if (p.no_subgroup) d.subgroup_arithmetic = false;
  if (p.no_texels) d.texel_buffers = false;
}

}  // namespace hvk
