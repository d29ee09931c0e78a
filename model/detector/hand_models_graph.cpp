#include "model/detector/hand_models_graph.h"

#include "model/detector/graph_cpu.h"
#include "model/detector/graph_vk.h"
#include "model/io/array.h"
#include "model/io/detector_models.h"
#include "model/io/tflite.h"
#include "model/ops/device.h"
#include "model/ref/gemm.h"

#include <algorithm>
#include <map>

namespace haptic::detect {

namespace {

constexpr size_t kPalmIn = 192 * 192 * 3, kLandmarkIn = 224 * 224 * 3;
constexpr size_t kAnchors = 2016, kCoords = 18;

// One graph on one backend, planned for up to `batch` images; a call with more runs in chunks
// of that size. On Vulkan a plan serves exactly its batch, so smaller calls (one hand of two)
// get their own plan, made on first use, rather than paying for padding images.
class Graph {
 public:
  Graph(tflite::Model m, GraphBackend b, ops::Device* dev, int batch)
      : model_(std::move(m)), dev_(dev), batch_(std::max(batch, 1)) {
    if (b == GraphBackend::Cpu) cpu_ = std::make_unique<detector::GraphCpu>(model_, batch_);
  }

  // out[k] receives output k of every image, image-major.
  void run(const float* in, size_t per_image, int n, std::vector<std::vector<float>>& out) {
    out.assign(model_.outputs.size(), {});
    for (int done = 0; done < n;) {
      const int k = std::min(batch_, n - done);
      const float* x = in + size_t(done) * per_image;
      if (cpu_) {
        cpu_->run(x, k);
        for (size_t o = 0; o < out.size(); ++o) append(out[o], cpu_->output(int(o)));
      } else {
        detector::GraphVk& g = vk(k);
        g.run(x);
        for (size_t o = 0; o < out.size(); ++o) append(out[o], g.output(int(o)));
      }
      done += k;
    }
  }

 private:
  static void append(std::vector<float>& v, std::span<const float> s) {
    v.insert(v.end(), s.begin(), s.end());
  }
  detector::GraphVk& vk(int k) {
    auto it = vk_.find(k);
    if (it == vk_.end()) it = vk_.emplace(k, std::make_unique<detector::GraphVk>(model_, *dev_, k)).first;
    return *it->second;
  }

  tflite::Model model_;
  ops::Device* dev_;
  int batch_;
  std::unique_ptr<detector::GraphCpu> cpu_;
  std::map<int, std::unique_ptr<detector::GraphVk>> vk_;
};

// The output of `m` called `name` as the graph's k-th output, checked to have `per_image`
// values per image, so a model of another shape is refused at load rather than misread.
int output_slot(const tflite::Model& m, const std::string& name, int64_t per_image) {
  const int t = m.output_index(name);
  const auto& shape = m.tensor(t).shape;
  int64_t n = 1;
  for (size_t i = 1; i < shape.size(); ++i) n *= shape[i];
  if (shape.empty() || shape[0] != 1 || n != per_image)
    throw InputError(m.where + ": output '" + name + "' has " + std::to_string(n) +
                     " values per image, the tracker expects " + std::to_string(per_image));
  return int(std::find(m.outputs.begin(), m.outputs.end(), t) - m.outputs.begin());
}

void check_input(const tflite::Model& m, int side) {
  const auto& s = m.tensor(m.input_index("input_1")).shape;
  if (s != std::vector<int32_t>{1, side, side, 3})
    throw InputError(m.where + ": input 'input_1' is not (1, " + std::to_string(side) + ", " +
                     std::to_string(side) + ", 3)");
}

class GraphHandModels : public HandModels {
 public:
  explicit GraphHandModels(const HandModelsOptions& o) {
    if (o.model != "full" && o.model != "lite")
      throw InputError("--model: '" + o.model + "' (expected full or lite)");
    if (o.backend == GraphBackend::Vulkan) {
      dev_ = std::make_unique<ops::Device>(o.device);
      device_name_ = dev_->ctx().info().name;
      // A GPU runs several palm images in about the time of one; a CPU device does not (the
      // GPU profile takes the GPU's batch).
      palm_ahead_ = dev_->ctx().info().cpu_kernels ? 1 : 8;
    } else {
      device_name_ = "cpu (" + ref::gemm_description() + ")";
    }
    tflite::Model palm = tflite::read_tflite(detector_model_path("palm_detection_" + o.model, o.models_dir));
    tflite::Model lm = tflite::read_tflite(detector_model_path("hand_landmark_" + o.model, o.models_dir));
    check_input(palm, 192);
    check_input(lm, 224);
    palm_boxes_ = output_slot(palm, "Identity", kAnchors * kCoords);
    palm_scores_ = output_slot(palm, "Identity_1", kAnchors);
    lm_xyz_ = output_slot(lm, "Identity", 63);
    lm_presence_ = output_slot(lm, "Identity_1", 1);
    lm_handed_ = output_slot(lm, "Identity_2", 1);
    lm_world_ = output_slot(lm, "Identity_3", 63);
    palm_ = std::make_unique<Graph>(std::move(palm), o.backend, dev_.get(), std::max(o.palm_batch, palm_ahead_));
    lm_ = std::make_unique<Graph>(std::move(lm), o.backend, dev_.get(), o.landmark_batch);
  }

  std::vector<PalmRaw> palm(std::span<const float> images, int n) override {
    check_size(images, n, kPalmIn, "palm");
    palm_->run(images.data(), kPalmIn, n, out_);
    std::vector<PalmRaw> r(static_cast<size_t>(n));
    for (int i = 0; i < n; ++i) {
      const float* b = out_[palm_boxes_].data() + size_t(i) * kAnchors * kCoords;
      const float* s = out_[palm_scores_].data() + size_t(i) * kAnchors;
      r[i].regressors.assign(b, b + kAnchors * kCoords);
      r[i].logits.assign(s, s + kAnchors);
    }
    return r;
  }

  std::vector<LandmarkRaw> landmarks(std::span<const float> crops, int n) override {
    check_size(crops, n, kLandmarkIn, "landmark");
    lm_->run(crops.data(), kLandmarkIn, n, out_);
    std::vector<LandmarkRaw> r(static_cast<size_t>(n));
    for (int i = 0; i < n; ++i) {
      std::copy_n(out_[lm_xyz_].data() + size_t(i) * 63, 63, r[i].xyz.begin());
      std::copy_n(out_[lm_world_].data() + size_t(i) * 63, 63, r[i].world.begin());
      r[i].presence = out_[lm_presence_][i];
      r[i].handedness = out_[lm_handed_][i];
    }
    return r;
  }

  std::string device_name() const override { return device_name_; }
  int preferred_palm_batch() const override { return palm_ahead_; }

 private:
  static void check_size(std::span<const float> x, int n, size_t per, const char* what) {
    if (n < 0 || x.size() != size_t(n) * per)
      throw std::invalid_argument(std::string(what) + " model: " + std::to_string(x.size()) +
                                  " floats for " + std::to_string(n) + " images");
  }

  std::unique_ptr<ops::Device> dev_;  // before the graphs, which use it
  std::string device_name_;
  int palm_ahead_ = 1;
  std::unique_ptr<Graph> palm_, lm_;
  std::vector<std::vector<float>> out_;
  int palm_boxes_ = 0, palm_scores_ = 0, lm_xyz_ = 0, lm_presence_ = 0, lm_handed_ = 0, lm_world_ = 0;
};

}  // namespace

std::unique_ptr<HandModels> make_hand_models(const HandModelsOptions& o) {
  return std::make_unique<GraphHandModels>(o);
}

}  // namespace haptic::detect
