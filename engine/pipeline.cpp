#include "engine/pipeline.h"

#include "engine/shader_limits.h"

#include <cctype>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>

#include <unistd.h>

namespace hvk {

namespace {
std::vector<char> read_all(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) return {};
  return {std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>()};
}
}  // namespace

std::string PipelineCache::default_cache_path(const Context& ctx) {
  if (const char* p = std::getenv("HAPTIC_PIPELINE_CACHE")) return p;
  std::filesystem::path dir;
  if (const char* x = std::getenv("XDG_CACHE_HOME"); x && *x)
    dir = std::filesystem::path(x) / "haptic-vk";
  else if (const char* h = std::getenv("HOME"); h && *h)
    dir = std::filesystem::path(h) / ".cache" / "haptic-vk";
  else
    return "";
  std::string dev;
  for (char c : ctx.info().name) dev += std::isalnum(static_cast<unsigned char>(c)) ? c : '_';
  return (dir / ("pipelines-" + dev + ".bin")).string();
}

PipelineCache::PipelineCache(const Context& ctx) : PipelineCache(ctx, default_cache_path(ctx)) {}

PipelineCache::PipelineCache(const Context& ctx, std::string disk_path)
    : ctx_(ctx), disk_path_(std::move(disk_path)) {
  std::vector<char> data;
  if (!disk_path_.empty()) data = read_all(disk_path_);
  VkPipelineCacheCreateInfo ci{VK_STRUCTURE_TYPE_PIPELINE_CACHE_CREATE_INFO};
  // The driver checks the header (vendor, device, UUID) and ignores data that is not its own.
  ci.initialDataSize = data.size();
  ci.pInitialData = data.empty() ? nullptr : data.data();
  if (vkCreatePipelineCache(ctx.device(), &ci, nullptr, &cache_) != VK_SUCCESS) {
    ci.initialDataSize = 0;
    ci.pInitialData = nullptr;
    HVK_CHECK(vkCreatePipelineCache(ctx.device(), &ci, nullptr, &cache_));
  }
}

PipelineCache::~PipelineCache() {
  try {
    save();
  } catch (...) {
    // A cache that cannot be written costs time on the next start, nothing else.
  }
  for (auto& [k, p] : pipelines_) {
    vkDestroyPipeline(ctx_.device(), p->pipeline, nullptr);
    vkDestroyPipelineLayout(ctx_.device(), p->layout, nullptr);
    vkDestroyDescriptorSetLayout(ctx_.device(), p->set_layout, nullptr);
  }
  vkDestroyPipelineCache(ctx_.device(), cache_, nullptr);
}

void PipelineCache::save() const {
  if (disk_path_.empty() || pipelines_.empty()) return;
  size_t n = 0;
  if (vkGetPipelineCacheData(ctx_.device(), cache_, &n, nullptr) != VK_SUCCESS || n == 0) return;
  std::vector<char> data(n);
  if (vkGetPipelineCacheData(ctx_.device(), cache_, &n, data.data()) != VK_SUCCESS) return;
  std::error_code ec;
  std::filesystem::create_directories(std::filesystem::path(disk_path_).parent_path(), ec);
  std::string tmp = disk_path_ + ".tmp" + std::to_string(::getpid());
  {
    std::ofstream f(tmp, std::ios::binary);
    if (!f) return;
    f.write(data.data(), static_cast<std::streamsize>(n));
    if (!f) return;
  }
  std::filesystem::rename(tmp, disk_path_, ec);
  if (ec) std::filesystem::remove(tmp, ec);
}

const Pipeline& PipelineCache::get(const std::string& name, std::span<const uint32_t> spirv,
                                   uint32_t bindings, uint32_t push_bytes,
                                   std::span<const uint32_t> spec, uint32_t texel_mask) {
  std::vector<uint32_t> spec_v(spec.begin(), spec.end());
  auto key = std::make_tuple(name, spec_v, bindings, push_bytes, texel_mask);
  if (auto it = pipelines_.find(key); it != pipelines_.end()) return *it->second;
  if (push_bytes > ctx_.limits().maxPushConstantsSize)
    throw Error("shader " + name + " needs " + std::to_string(push_bytes) +
                " bytes of push constants; the device allows " +
                std::to_string(ctx_.limits().maxPushConstantsSize));
  // Workgroup size and shared memory against the device (engine/shader_limits.h).
  if (std::string e = exceeded_limit(name, shader_needs(spirv, spec), ctx_.limits()); !e.empty()) throw Error(e);

  auto p = std::make_unique<Pipeline>();
  p->name = name;
  p->bindings = bindings;
  p->push_bytes = push_bytes;
  p->texel_mask = texel_mask;
  std::vector<VkDescriptorSetLayoutBinding> b(bindings);
  for (uint32_t i = 0; i < bindings; ++i)
    b[i] = {i, (texel_mask >> i & 1) ? VK_DESCRIPTOR_TYPE_UNIFORM_TEXEL_BUFFER
                                     : VK_DESCRIPTOR_TYPE_STORAGE_BUFFER,
            1, VK_SHADER_STAGE_COMPUTE_BIT, nullptr};
  VkDescriptorSetLayoutCreateInfo dl{VK_STRUCTURE_TYPE_DESCRIPTOR_SET_LAYOUT_CREATE_INFO};
  dl.bindingCount = bindings;
  dl.pBindings = b.data();
  HVK_CHECK(vkCreateDescriptorSetLayout(ctx_.device(), &dl, nullptr, &p->set_layout));
  VkPushConstantRange pr{VK_SHADER_STAGE_COMPUTE_BIT, 0, push_bytes};
  VkPipelineLayoutCreateInfo pl{VK_STRUCTURE_TYPE_PIPELINE_LAYOUT_CREATE_INFO};
  pl.setLayoutCount = 1;
  pl.pSetLayouts = &p->set_layout;
  pl.pushConstantRangeCount = push_bytes ? 1 : 0;
  pl.pPushConstantRanges = push_bytes ? &pr : nullptr;
  HVK_CHECK(vkCreatePipelineLayout(ctx_.device(), &pl, nullptr, &p->layout));

  VkShaderModuleCreateInfo sm{VK_STRUCTURE_TYPE_SHADER_MODULE_CREATE_INFO};
  sm.codeSize = spirv.size() * sizeof(uint32_t);
  sm.pCode = spirv.data();
  VkShaderModule module = VK_NULL_HANDLE;
  HVK_CHECK(vkCreateShaderModule(ctx_.device(), &sm, nullptr, &module));

  std::vector<VkSpecializationMapEntry> entries(spec_v.size());
  for (uint32_t i = 0; i < spec_v.size(); ++i)
    entries[i] = {i, i * 4u, 4};
  VkSpecializationInfo si{static_cast<uint32_t>(entries.size()), entries.data(),
                          spec_v.size() * 4, spec_v.data()};
  VkComputePipelineCreateInfo ci{VK_STRUCTURE_TYPE_COMPUTE_PIPELINE_CREATE_INFO};
  ci.stage = {VK_STRUCTURE_TYPE_PIPELINE_SHADER_STAGE_CREATE_INFO};
  ci.stage.stage = VK_SHADER_STAGE_COMPUTE_BIT;
  ci.stage.module = module;
  ci.stage.pName = "main";
  ci.stage.pSpecializationInfo = spec_v.empty() ? nullptr : &si;
  ci.layout = p->layout;
  VkResult r = vkCreateComputePipelines(ctx_.device(), cache_, 1, &ci, nullptr, &p->pipeline);
  vkDestroyShaderModule(ctx_.device(), module, nullptr);
  if (r != VK_SUCCESS) {
    vkDestroyPipelineLayout(ctx_.device(), p->layout, nullptr);
    vkDestroyDescriptorSetLayout(ctx_.device(), p->set_layout, nullptr);
    fail(r, ("vkCreateComputePipelines(" + name + ")").c_str(), __FILE__, __LINE__);
  }
  const Pipeline& ref = *p;
  pipelines_.emplace(std::move(key), std::move(p));
  return ref;
}

}  // namespace hvk
