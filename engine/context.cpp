#include "engine/context.h"

#include "engine/coverage.h"

#include <algorithm>
#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <mutex>

namespace hvk {
namespace {

std::atomic<uint64_t> g_validation_messages{0};
// The instance of the newest live Context: volk's function table must point at a live
// instance after list_devices() destroys its temporary one.
std::atomic<VkInstance> g_live_instance{VK_NULL_HANDLE};

VKAPI_ATTR VkBool32 VKAPI_CALL on_validation(VkDebugUtilsMessageSeverityFlagBitsEXT severity,
                                             VkDebugUtilsMessageTypeFlagsEXT,
                                             const VkDebugUtilsMessengerCallbackDataEXT* data,
                                             void*) {
  if (severity >= VK_DEBUG_UTILS_MESSAGE_SEVERITY_WARNING_BIT_EXT) {
    g_validation_messages.fetch_add(1);
    std::fprintf(stderr, "[vulkan validation] %s\n", data->pMessage ? data->pMessage : "");
  }
  return VK_FALSE;
}

void init_loader() {
  static std::once_flag once;
  static VkResult result = VK_SUCCESS;
  std::call_once(once, [] { result = volkInitialize(); });
  if (result != VK_SUCCESS)
    throw Error("no Vulkan loader found (libvulkan.so.1); install the Vulkan loader and a driver "
                "(e.g. Debian's libvulkan1 and mesa-vulkan-drivers), or use --backend cpu");
}

bool env_flag(const char* name) {
  const char* v = std::getenv(name);
  return v && *v && std::strcmp(v, "0") != 0;
}

bool has_layer(const char* name) {
  uint32_t n = 0;
  vkEnumerateInstanceLayerProperties(&n, nullptr);
  std::vector<VkLayerProperties> layers(n);
  vkEnumerateInstanceLayerProperties(&n, layers.data());
  for (auto& l : layers)
    if (std::strcmp(l.layerName, name) == 0) return true;
  return false;
}

bool layer_has_extension(const char* layer, const char* name) {
  uint32_t n = 0;
  vkEnumerateInstanceExtensionProperties(layer, &n, nullptr);
  std::vector<VkExtensionProperties> ext(n);
  vkEnumerateInstanceExtensionProperties(layer, &n, ext.data());
  for (auto& e : ext)
    if (std::strcmp(e.extensionName, name) == 0) return true;
  return false;
}

bool has_device_extension(VkPhysicalDevice pd, const char* name) {
  uint32_t n = 0;
  vkEnumerateDeviceExtensionProperties(pd, nullptr, &n, nullptr);
  std::vector<VkExtensionProperties> ext(n);
  vkEnumerateDeviceExtensionProperties(pd, nullptr, &n, ext.data());
  for (auto& e : ext)
    if (std::strcmp(e.extensionName, name) == 0) return true;
  return false;
}

const char* type_name(VkPhysicalDeviceType t) {
  switch (t) {
    case VK_PHYSICAL_DEVICE_TYPE_DISCRETE_GPU: return "discrete";
    case VK_PHYSICAL_DEVICE_TYPE_INTEGRATED_GPU: return "integrated";
    case VK_PHYSICAL_DEVICE_TYPE_VIRTUAL_GPU: return "virtual";
    case VK_PHYSICAL_DEVICE_TYPE_CPU: return "cpu";
    default: return "other";
  }
}

int type_rank(const std::string& t) {
  if (t == "discrete") return 0;
  if (t == "integrated") return 1;
  if (t == "virtual") return 2;
  if (t == "cpu") return 3;
  return 4;
}

VkInstance make_instance(bool validate, bool* debug_utils) {
  init_loader();
  VkApplicationInfo app{VK_STRUCTURE_TYPE_APPLICATION_INFO};
  app.pApplicationName = "haptic-vk";
  app.pEngineName = "haptic-vk";
  app.apiVersion = VK_API_VERSION_1_1;
  std::vector<const char*> layers, exts;
  *debug_utils = false;
  if (validate) {
    if (!has_layer("VK_LAYER_KHRONOS_validation"))
      throw Error("HAPTIC_VK_VALIDATE is set but VK_LAYER_KHRONOS_validation is not installed "
                  "(Debian package vulkan-validationlayers)");
    layers.push_back("VK_LAYER_KHRONOS_validation");
    exts.push_back(VK_EXT_DEBUG_UTILS_EXTENSION_NAME);
    *debug_utils = true;
  }
  // Synchronization validation with the rest (HAPTIC_VK_VALIDATE_SYNC=0 leaves it out): a
  // missing barrier that an in-order CPU device forgives is a race on a GPU, and only this
  // checks hazards rather than values.
  static const VkValidationFeatureEnableEXT kSync =
      VK_VALIDATION_FEATURE_ENABLE_SYNCHRONIZATION_VALIDATION_EXT;
  VkValidationFeaturesEXT features{VK_STRUCTURE_TYPE_VALIDATION_FEATURES_EXT};
  const char* sync_env = std::getenv("HAPTIC_VK_VALIDATE_SYNC");
  const bool sync = validate && !(sync_env && std::strcmp(sync_env, "0") == 0);
  if (sync) {
    if (!layer_has_extension("VK_LAYER_KHRONOS_validation", VK_EXT_VALIDATION_FEATURES_EXTENSION_NAME))
      throw Error("synchronization validation needs VK_EXT_validation_features, which this "
                  "VK_LAYER_KHRONOS_validation lacks (HAPTIC_VK_VALIDATE_SYNC=0 runs without it)");
    exts.push_back(VK_EXT_VALIDATION_FEATURES_EXTENSION_NAME);
    features.enabledValidationFeatureCount = 1;
    features.pEnabledValidationFeatures = &kSync;
  }
  VkInstanceCreateInfo ci{VK_STRUCTURE_TYPE_INSTANCE_CREATE_INFO};
  if (sync) ci.pNext = &features;
  ci.pApplicationInfo = &app;
  ci.enabledLayerCount = static_cast<uint32_t>(layers.size());
  ci.ppEnabledLayerNames = layers.data();
  ci.enabledExtensionCount = static_cast<uint32_t>(exts.size());
  ci.ppEnabledExtensionNames = exts.data();
  VkInstance inst = VK_NULL_HANDLE;
  VkResult r = vkCreateInstance(&ci, nullptr, &inst);
  if (r == VK_ERROR_INCOMPATIBLE_DRIVER)
    throw Error("no Vulkan driver found (vkCreateInstance: VK_ERROR_INCOMPATIBLE_DRIVER); install "
                "a driver such as Debian's mesa-vulkan-drivers, or use --backend cpu");
  HVK_CHECK(r);
  // Device functions too, through the loader's dispatching trampolines rather than
  // volkLoadDevice's per-device pointers: volk's table is global, and a process may hold
  // several contexts (tests, a second device) at once.
  volkLoadInstance(inst);
  return inst;
}

// The probe behind DeviceInfo::coop_matmul_f16: the features the shader's capabilities need,
// and the one matrix shape it uses among those the driver lists.
bool coop_matmul_f16_usable(VkPhysicalDevice pd, uint32_t api_version) {
  if (!has_device_extension(pd, VK_NV_COOPERATIVE_MATRIX_EXTENSION_NAME) ||
      !vkGetPhysicalDeviceCooperativeMatrixPropertiesNV)
    return false;
  if (api_version < VK_API_VERSION_1_2 && !has_device_extension(pd, VK_KHR_VULKAN_MEMORY_MODEL_EXTENSION_NAME))
    return false;
  VkPhysicalDeviceCooperativeMatrixFeaturesNV cm{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_COOPERATIVE_MATRIX_FEATURES_NV};
  VkPhysicalDeviceVulkanMemoryModelFeatures mm{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_VULKAN_MEMORY_MODEL_FEATURES};
  cm.pNext = &mm;
  VkPhysicalDeviceFeatures2 f2{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_FEATURES_2};
  f2.pNext = &cm;
  vkGetPhysicalDeviceFeatures2(pd, &f2);
  if (!cm.cooperativeMatrix || !mm.vulkanMemoryModel) return false;
  uint32_t n = 0;
  if (vkGetPhysicalDeviceCooperativeMatrixPropertiesNV(pd, &n, nullptr) != VK_SUCCESS) return false;
  std::vector<VkCooperativeMatrixPropertiesNV> props(n, {VK_STRUCTURE_TYPE_COOPERATIVE_MATRIX_PROPERTIES_NV});
  if (vkGetPhysicalDeviceCooperativeMatrixPropertiesNV(pd, &n, props.data()) != VK_SUCCESS) return false;
  for (const auto& c : props)
    if (c.MSize == 16 && c.NSize == 16 && c.KSize == 16 && c.AType == VK_COMPONENT_TYPE_FLOAT16_NV &&
        c.BType == VK_COMPONENT_TYPE_FLOAT16_NV && c.CType == VK_COMPONENT_TYPE_FLOAT32_NV &&
        c.DType == VK_COMPONENT_TYPE_FLOAT32_NV && c.scope == VK_SCOPE_SUBGROUP_NV)
      return true;
  return false;
}

DeviceInfo describe(VkPhysicalDevice pd, uint32_t index, const DeviceProfile& profile) {
  DeviceInfo d;
  d.index = index;
  VkPhysicalDeviceSubgroupProperties sub{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_SUBGROUP_PROPERTIES};
  VkPhysicalDeviceDriverProperties drv{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_DRIVER_PROPERTIES};
  VkPhysicalDeviceProperties2 p2{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_PROPERTIES_2};
  p2.pNext = &sub;
  bool has_driver_props = has_device_extension(pd, VK_KHR_DRIVER_PROPERTIES_EXTENSION_NAME);
  if (has_driver_props) sub.pNext = &drv;
  vkGetPhysicalDeviceProperties2(pd, &p2);
  const auto& p = p2.properties;
  d.name = p.deviceName;
  d.type = type_name(p.deviceType);
  d.api_version = p.apiVersion;
  d.driver = has_driver_props ? std::string(drv.driverName) + " " + drv.driverInfo : "";
  d.subgroup_size = sub.subgroupSize;
  d.subgroup_arithmetic = (sub.supportedStages & VK_SHADER_STAGE_COMPUTE_BIT) &&
                          (sub.supportedOperations & VK_SUBGROUP_FEATURE_ARITHMETIC_BIT);
  d.texel_buffers = true;
  for (VkFormat f : {VK_FORMAT_R32_SFLOAT, VK_FORMAT_R32G32B32A32_SFLOAT, VK_FORMAT_R16_SFLOAT,
                     VK_FORMAT_R16G16B16A16_SFLOAT}) {
    VkFormatProperties fp{};
    vkGetPhysicalDeviceFormatProperties(pd, f, &fp);
    d.texel_buffers = d.texel_buffers && (fp.bufferFeatures & VK_FORMAT_FEATURE_UNIFORM_TEXEL_BUFFER_BIT);
  }
  d.max_texel_elements = p.limits.maxTexelBufferElements;
  d.max_shared_memory = p.limits.maxComputeSharedMemorySize;
  d.max_workgroup_invocations = p.limits.maxComputeWorkGroupInvocations;
  d.max_storage_buffer_range = p.limits.maxStorageBufferRange;
  d.timestamps = p.limits.timestampComputeAndGraphics && p.limits.timestampPeriod > 0;
  d.timestamp_period_ns = p.limits.timestampPeriod;

  VkPhysicalDevice16BitStorageFeatures s16{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_16BIT_STORAGE_FEATURES};
  VkPhysicalDeviceShaderFloat16Int8Features f16{
      VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_SHADER_FLOAT16_INT8_FEATURES};
  VkPhysicalDeviceFeatures2 f2{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_FEATURES_2};
  f2.pNext = &s16;
  bool f16_queryable = p.apiVersion >= VK_API_VERSION_1_2 ||
                       has_device_extension(pd, VK_KHR_SHADER_FLOAT16_INT8_EXTENSION_NAME);
  if (f16_queryable) s16.pNext = &f16;
  vkGetPhysicalDeviceFeatures2(pd, &f2);
  d.storage_16bit = s16.storageBuffer16BitAccess;
  d.shader_float16 = f16_queryable && f16.shaderFloat16;
  d.cooperative_matrix = has_device_extension(pd, "VK_KHR_cooperative_matrix");
  d.coop_matmul_f16 = d.shader_float16 && d.subgroup_size == 32 && d.max_shared_memory >= 28 * 1024 &&
                      coop_matmul_f16_usable(pd, p.apiVersion);

  VkPhysicalDeviceMemoryProperties mem;
  vkGetPhysicalDeviceMemoryProperties(pd, &mem);
  for (uint32_t i = 0; i < mem.memoryHeapCount; ++i) {
    if (mem.memoryHeaps[i].flags & VK_MEMORY_HEAP_DEVICE_LOCAL_BIT)
      d.device_local_bytes += mem.memoryHeaps[i].size;
    else
      d.host_bytes += mem.memoryHeaps[i].size;
  }
  apply_profile(profile, d);
  return d;
}

std::vector<VkPhysicalDevice> physical_devices(VkInstance inst) {
  uint32_t n = 0;
  HVK_CHECK(vkEnumeratePhysicalDevices(inst, &n, nullptr));
  std::vector<VkPhysicalDevice> pds(n);
  HVK_CHECK(vkEnumeratePhysicalDevices(inst, &n, pds.data()));
  return pds;
}

}  // namespace

uint64_t validation_message_count() { return g_validation_messages.load(); }

std::vector<DeviceInfo> Context::list_devices() { return list_devices(DeviceProfile::from_env()); }

std::vector<DeviceInfo> Context::list_devices(const DeviceProfile& profile) {
  bool debug = false;
  VkInstance inst = make_instance(false, &debug);
  std::vector<DeviceInfo> out;
  auto pds = physical_devices(inst);
  for (uint32_t i = 0; i < pds.size(); ++i) out.push_back(describe(pds[i], i, profile));
  vkDestroyInstance(inst, nullptr);
  if (VkInstance live = g_live_instance.load()) volkLoadInstance(live);
  return out;
}

uint32_t Context::choose_device(const std::vector<DeviceInfo>& devices,
                                const ContextOptions& options) {
  if (devices.empty())
    throw Error("no Vulkan device found; install a driver (e.g. Debian's mesa-vulkan-drivers for "
                "the CPU device lavapipe) or use --backend cpu");
  std::optional<uint32_t> want = options.device_index;
  if (!want) {
    if (const char* env = std::getenv("HAPTIC_VK_DEVICE"); env && *env) {
      char* end = nullptr;
      long v = std::strtol(env, &end, 10);
      if (*end != '\0' || v < 0)
        throw Error(std::string("HAPTIC_VK_DEVICE='") + env + "' is not a device index");
      want = static_cast<uint32_t>(v);
    }
  }
  if (want) {
    if (*want >= devices.size())
      throw Error("Vulkan device " + std::to_string(*want) + " requested but only " +
                  std::to_string(devices.size()) + " found (see 'haptic devices')");
    return *want;
  }
  uint32_t best = 0;
  for (uint32_t i = 1; i < devices.size(); ++i)
    if (type_rank(devices[i].type) < type_rank(devices[best].type)) best = i;
  return best;
}

Context::Context(const ContextOptions& options) {
  validating_ = options.validate ? *options.validate : env_flag("HAPTIC_VK_VALIDATE");
  const DeviceProfile profile = options.profile ? *options.profile : DeviceProfile::from_env();
  forbid_device_mapping_ = options.forbid_device_mapping || profile.gpu;
  bool debug_utils = false;
  instance_ = make_instance(validating_, &debug_utils);
  try {
    if (debug_utils) {
      VkDebugUtilsMessengerCreateInfoEXT mi{VK_STRUCTURE_TYPE_DEBUG_UTILS_MESSENGER_CREATE_INFO_EXT};
      mi.messageSeverity = VK_DEBUG_UTILS_MESSAGE_SEVERITY_WARNING_BIT_EXT |
                           VK_DEBUG_UTILS_MESSAGE_SEVERITY_ERROR_BIT_EXT;
      mi.messageType = VK_DEBUG_UTILS_MESSAGE_TYPE_GENERAL_BIT_EXT |
                       VK_DEBUG_UTILS_MESSAGE_TYPE_VALIDATION_BIT_EXT |
                       VK_DEBUG_UTILS_MESSAGE_TYPE_PERFORMANCE_BIT_EXT;
      mi.pfnUserCallback = on_validation;
      HVK_CHECK(vkCreateDebugUtilsMessengerEXT(instance_, &mi, nullptr, &messenger_));
    }
    auto pds = physical_devices(instance_);
    std::vector<DeviceInfo> infos;
    for (uint32_t i = 0; i < pds.size(); ++i) infos.push_back(describe(pds[i], i, profile));
    uint32_t chosen = choose_device(infos, options);
    physical_ = pds[chosen];
    info_ = infos[chosen];
    VkPhysicalDeviceProperties props;
    vkGetPhysicalDeviceProperties(physical_, &props);
    limits_ = props.limits;
    vkGetPhysicalDeviceMemoryProperties(physical_, &memory_);

    uint32_t nq = 0;
    vkGetPhysicalDeviceQueueFamilyProperties(physical_, &nq, nullptr);
    std::vector<VkQueueFamilyProperties> qf(nq);
    vkGetPhysicalDeviceQueueFamilyProperties(physical_, &nq, qf.data());
    // A compute-only family is the one that runs beside graphics work on GPUs; any compute
    // family works otherwise.
    int family = -1;
    for (uint32_t i = 0; i < nq; ++i)
      if ((qf[i].queueFlags & VK_QUEUE_COMPUTE_BIT) && !(qf[i].queueFlags & VK_QUEUE_GRAPHICS_BIT)) {
        family = static_cast<int>(i);
        break;
      }
    if (family < 0)
      for (uint32_t i = 0; i < nq; ++i)
        if (qf[i].queueFlags & VK_QUEUE_COMPUTE_BIT) {
          family = static_cast<int>(i);
          break;
        }
    if (family < 0) throw Error("Vulkan device '" + info_.name + "' has no compute queue");
    queue_family_ = static_cast<uint32_t>(family);
    coverage_note::queue(queue_family_, qf[queue_family_].queueFlags);
    coverage_note::profile(info_.name + ": " + info_.profile);
    info_.timestamps = info_.timestamps && qf[queue_family_].timestampValidBits > 0;

    float prio = 1.f;
    VkDeviceQueueCreateInfo qi{VK_STRUCTURE_TYPE_DEVICE_QUEUE_CREATE_INFO};
    qi.queueFamilyIndex = queue_family_;
    qi.queueCount = 1;
    qi.pQueuePriorities = &prio;

    VkPhysicalDevice16BitStorageFeatures s16{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_16BIT_STORAGE_FEATURES};
    s16.storageBuffer16BitAccess = info_.storage_16bit;
    VkPhysicalDeviceShaderFloat16Int8Features f16{
        VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_SHADER_FLOAT16_INT8_FEATURES};
    f16.shaderFloat16 = info_.shader_float16;
    std::vector<const char*> exts;
    if (info_.shader_float16) {
      s16.pNext = &f16;
      if (info_.api_version < VK_API_VERSION_1_2)
        exts.push_back(VK_KHR_SHADER_FLOAT16_INT8_EXTENSION_NAME);
    }
    // The cooperative-matrix matmul's SPIR-V declares CooperativeMatrixNV and VulkanMemoryModel.
    VkPhysicalDeviceCooperativeMatrixFeaturesNV cm{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_COOPERATIVE_MATRIX_FEATURES_NV};
    VkPhysicalDeviceVulkanMemoryModelFeatures mm{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_VULKAN_MEMORY_MODEL_FEATURES};
    if (info_.coop_matmul_f16) {
      cm.cooperativeMatrix = VK_TRUE;
      mm.vulkanMemoryModel = VK_TRUE;
      cm.pNext = &mm;
      mm.pNext = s16.pNext;
      s16.pNext = &cm;
      exts.push_back(VK_NV_COOPERATIVE_MATRIX_EXTENSION_NAME);
      if (info_.api_version < VK_API_VERSION_1_2) exts.push_back(VK_KHR_VULKAN_MEMORY_MODEL_EXTENSION_NAME);
    }
    // What each heap has left, where the driver says: the memory-type choice keeps allocations
    // inside it (engine/memory_choice.h). Querying it needs the extension enabled.
    const bool budget = info_.api_version >= VK_API_VERSION_1_1 &&
                        vkGetPhysicalDeviceMemoryProperties2 &&
                        has_device_extension(physical_, VK_EXT_MEMORY_BUDGET_EXTENSION_NAME);
    if (budget) exts.push_back(VK_EXT_MEMORY_BUDGET_EXTENSION_NAME);
    VkPhysicalDeviceFeatures2 f2{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_FEATURES_2};
    f2.pNext = &s16;
    VkDeviceCreateInfo di{VK_STRUCTURE_TYPE_DEVICE_CREATE_INFO};
    di.pNext = &f2;
    di.queueCreateInfoCount = 1;
    di.pQueueCreateInfos = &qi;
    di.enabledExtensionCount = static_cast<uint32_t>(exts.size());
    di.ppEnabledExtensionNames = exts.data();
    HVK_CHECK(vkCreateDevice(physical_, &di, nullptr, &device_));
    vkGetDeviceQueue(device_, queue_family_, 0, &queue_);
    if (budget) {
      VkPhysicalDeviceMemoryBudgetPropertiesEXT b{
          VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_MEMORY_BUDGET_PROPERTIES_EXT};
      VkPhysicalDeviceMemoryProperties2 m2{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_MEMORY_PROPERTIES_2};
      m2.pNext = &b;
      vkGetPhysicalDeviceMemoryProperties2(physical_, &m2);
      for (uint32_t h = 0; h < m2.memoryProperties.memoryHeapCount; ++h)
        budget_at_open_.push_back(b.heapBudget[h] > b.heapUsage[h] ? b.heapBudget[h] - b.heapUsage[h]
                                                                   : 0);
    }
    VkFenceCreateInfo fi{VK_STRUCTURE_TYPE_FENCE_CREATE_INFO};
    HVK_CHECK(vkCreateFence(device_, &fi, nullptr, &fence_));
    g_live_instance.store(instance_);
  } catch (...) {
    if (device_) vkDestroyDevice(device_, nullptr);
    if (messenger_) vkDestroyDebugUtilsMessengerEXT(instance_, messenger_, nullptr);
    vkDestroyInstance(instance_, nullptr);
    throw;
  }
}

Context::~Context() {
  VkInstance self = instance_;
  g_live_instance.compare_exchange_strong(self, VK_NULL_HANDLE);
  if (device_) {
    vkDeviceWaitIdle(device_);
    vkDestroyFence(device_, fence_, nullptr);
    vkDestroyDevice(device_, nullptr);
  }
  if (messenger_) vkDestroyDebugUtilsMessengerEXT(instance_, messenger_, nullptr);
  if (instance_) vkDestroyInstance(instance_, nullptr);
}

std::vector<VkDeviceSize> Context::heap_available() const {
  std::vector<VkDeviceSize> left = budget_at_open_;
  for (size_t h = 0; h < left.size(); ++h) {
    const VkDeviceSize used = allocated_[h].load();
    left[h] = left[h] > used ? left[h] - used : 0;
  }
  return left;
}

void Context::count_allocation(uint32_t heap, VkDeviceSize bytes, bool freed) const {
  if (freed)
    allocated_[heap].fetch_sub(bytes);
  else
    allocated_[heap].fetch_add(bytes);
}

void Context::create_command_buffer(VkCommandPool* pool, VkCommandBuffer* cmd) const {
  VkCommandPoolCreateInfo pi{VK_STRUCTURE_TYPE_COMMAND_POOL_CREATE_INFO};
  pi.flags = VK_COMMAND_POOL_CREATE_RESET_COMMAND_BUFFER_BIT;
  pi.queueFamilyIndex = queue_family_;
  HVK_CHECK(vkCreateCommandPool(device_, &pi, nullptr, pool));
  VkCommandBufferAllocateInfo ai{VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO};
  ai.commandPool = *pool;
  ai.level = VK_COMMAND_BUFFER_LEVEL_PRIMARY;
  ai.commandBufferCount = 1;
  HVK_CHECK(vkAllocateCommandBuffers(device_, &ai, cmd));
}

void Context::submit_and_wait(VkCommandBuffer cmd) const {
  VkSubmitInfo si{VK_STRUCTURE_TYPE_SUBMIT_INFO};
  si.commandBufferCount = 1;
  si.pCommandBuffers = &cmd;
  HVK_CHECK(vkResetFences(device_, 1, &fence_));
  HVK_CHECK(vkQueueSubmit(queue_, 1, &si, fence_));
  HVK_CHECK(vkWaitForFences(device_, 1, &fence_, VK_TRUE, UINT64_MAX));
}

}  // namespace hvk
