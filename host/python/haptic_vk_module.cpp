// The Python module haptic_vk: the haptic_vk library (host/api/haptic_vk/api.h) with numpy
// arrays in and out. Compute runs with the GIL released; a progress callback takes it back
// for each call. Errors: haptic_vk::InputError (bad input, the program's message) becomes
// ValueError, anything else RuntimeError.
#include "haptic_vk/api.h"

#include <pybind11/functional.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <memory>
#include <optional>
#include <string>
#include <utility>

namespace py = pybind11;
using namespace pybind11::literals;

namespace {

// ---- arrays ----

// An owned array as numpy, without copying: the bytes move into a capsule the array keeps.
py::array to_numpy(haptic_vk::Array&& a) {
  auto* bytes = new std::vector<std::uint8_t>(std::move(a.bytes));
  py::capsule owner(bytes, [](void* p) { delete static_cast<std::vector<std::uint8_t>*>(p); });
  const py::dtype dt(a.dtype);
  std::vector<py::ssize_t> shape(a.shape.begin(), a.shape.end()), strides(a.shape.size());
  py::ssize_t step = dt.itemsize();
  for (size_t i = a.shape.size(); i-- > 0;) {
    strides[i] = step;
    step *= shape[i];
  }
  return py::array(dt, shape, strides, bytes->data(), owner);
}

py::dict to_numpy(haptic_vk::Arrays&& m) {
  py::dict d;
  for (auto& [k, a] : m) d[py::str(k)] = to_numpy(std::move(a));
  return d;
}

// Numpy's name of an array's dtype as the library spells it ("float32", "bool"); a byte order
// other than the machine's gives a name the library refuses (">f4"), never a misread array.
std::string dtype_name(const py::array& a) { return py::str(a.dtype()).cast<std::string>(); }

// Anything numpy takes, as a C-ordered array (a copy where the strides are not C order), kept
// alive by the returned object while the view is used.
struct HeldView {
  py::array array;
  haptic_vk::ArrayView view;
};

HeldView held_view(const py::handle& obj, const char* name) {
  py::module_ np = py::module_::import("numpy");
  HeldView h;
  h.array = py::array(np.attr("asarray")(obj, "order"_a = "C"));  // keeps 0-d arrays 0-d
  if (dtype_name(h.array) == "object")
    throw haptic_vk::InputError(std::string(name) + ": expected a numeric array, got an array of Python objects");
  h.view.data = h.array.data();
  h.view.dtype = dtype_name(h.array);
  h.view.shape.assign(h.array.shape(), h.array.shape() + h.array.ndim());
  return h;
}

// ---- videos ----

// A str or os.PathLike as a path.
std::string fspath(const py::handle& p) {
  return py::str(py::module_::import("os").attr("fspath")(p)).cast<std::string>();
}

bool is_path(const py::handle& p) {
  return py::isinstance<py::str>(p) || py::isinstance(p, py::module_::import("os").attr("PathLike"));
}

// A video argument: a path (str or os.PathLike) or frames (T, H, W, 3) uint8 RGB.
struct VideoArg {
  std::optional<std::string> path;
  py::array frames;  // C-contiguous uint8 (T, H, W, 3) when !path
  haptic_vk::Frames view;
};

std::string shape_text(const py::array& a) {
  std::string s = "(";
  for (py::ssize_t i = 0; i < a.ndim(); ++i) s += (i ? ", " : "") + std::to_string(a.shape(i));
  return s + (a.ndim() == 1 ? ",)" : ")");
}

VideoArg video_arg(const py::object& video, double fps) {
  VideoArg v;
  if (is_path(video)) {
    v.path = fspath(video);
    return v;
  }
  py::module_ np = py::module_::import("numpy");
  if (!py::isinstance(video, np.attr("ndarray")))
    throw haptic_vk::InputError("video: expected a path or a numpy array of frames (T, H, W, 3) uint8 RGB, got " +
                                py::str(py::type::of(video).attr("__name__")).cast<std::string>());
  py::array a = video;
  if (dtype_name(a) != "uint8")
    throw haptic_vk::InputError("video: expected frames of dtype uint8 (8-bit RGB), got " + dtype_name(a) +
                                " (convert with .astype(numpy.uint8) if the values are 0..255)");
  if (a.ndim() != 4 || a.shape(3) != 3)
    throw haptic_vk::InputError("video: expected frames of shape (T, H, W, 3), RGB, got " + shape_text(a));
  // Strided views (a crop, every other frame, a channel flip) are copied into C order here:
  // the library reads the frames as one dense block.
  v.frames = py::array(np.attr("asarray")(a, "order"_a = "C"));
  if (v.frames.shape(1) > (1 << 16) || v.frames.shape(2) > (1 << 16))
    throw haptic_vk::InputError("video: frames of " + std::to_string(v.frames.shape(2)) + "x" +
                                std::to_string(v.frames.shape(1)) + " pixels: expected at most 65536 a side");
  v.view.rgb = static_cast<const std::uint8_t*>(v.frames.data());
  v.view.count = v.frames.shape(0);
  v.view.height = int(v.frames.shape(1));
  v.view.width = int(v.frames.shape(2));
  v.view.fps = fps;
  return v;
}

// ---- progress ----

// A Python callable as the library's progress callback: called with the GIL, and a Python
// exception it raises (or a pending KeyboardInterrupt) stops the computation and is raised again
// once the call has returned.
struct Abort : std::runtime_error {
  Abort() : std::runtime_error("stopped by the progress callback") {}
};

class PyProgress {
 public:
  explicit PyProgress(py::object fn) : fn_(std::move(fn)) {}
  haptic_vk::ProgressFn fn() {
    return [this](const std::string& stage, int64_t done, int64_t total) {
      py::gil_scoped_acquire gil;
      try {
        if (PyErr_CheckSignals() != 0) throw py::error_already_set();
        if (!fn_.is_none()) fn_(stage, done, total);
      } catch (py::error_already_set& e) {
        error_.emplace(std::move(e));
        throw Abort();
      }
    };
  }
  // After the call, with the GIL held: the Python error that stopped it, if any.
  void rethrow() {
    if (error_) throw *error_;
  }

 private:
  py::object fn_;
  std::optional<py::error_already_set> error_;
};

// Runs `f` without the GIL; a stop by the progress callback raises the callback's error.
template <class F>
auto released(PyProgress& progress, F&& f) -> decltype(f()) {
  try {
    py::gil_scoped_release release;
    return f();
  } catch (const Abort&) {
    progress.rethrow();
    throw;
  }
}

// ---- JSON ----

py::object json_loads(const std::string& text) { return py::module_::import("json").attr("loads")(text); }

std::optional<float> opt_float(const py::object& o) {
  if (o.is_none()) return std::nullopt;
  return o.cast<float>();
}

// intrinsics: None, a dict with any of fx, fy, cx, cy, or a sequence (fx, fy, cx, cy).
void set_intrinsics(haptic_vk::RunOptions& o, const py::object& k) {
  if (k.is_none()) return;
  if (py::isinstance<py::dict>(k)) {
    py::dict d = k;
    for (auto item : d) {
      const std::string key = py::str(item.first).cast<std::string>();
      if (key != "fx" && key != "fy" && key != "cx" && key != "cy")
        throw haptic_vk::InputError("intrinsics: unknown key '" + key + "' (expected fx, fy, cx, cy)");
    }
    const auto get = [&](const char* key) { return d.contains(key) ? opt_float(d[key]) : std::nullopt; };
    o.fx = get("fx"), o.fy = get("fy"), o.cx = get("cx"), o.cy = get("cy");
    return;
  }
  const py::sequence s = k;
  if (s.size() != 4)
    throw haptic_vk::InputError("intrinsics: expected (fx, fy, cx, cy), got " + std::to_string(s.size()) + " values");
  o.fx = opt_float(s[0]), o.fy = opt_float(s[1]), o.cx = opt_float(s[2]), o.cy = opt_float(s[3]);
}

haptic_vk::DetectOptions detect_options(const std::string& model, const py::object& models_dir, int max_hands,
                                        int palm_batch) {
  haptic_vk::DetectOptions d;
  d.model = model;
  if (!models_dir.is_none()) d.models_dir = fspath(models_dir);
  d.max_hands = max_hands;
  d.palm_batch = palm_batch;
  return d;
}

py::dict track_dict(haptic_vk::Track&& t) {
  py::dict d = to_numpy(std::move(t.arrays));
  py::module_ np = py::module_::import("numpy");
  // As numpy loads the npz's strings: 0-d arrays of unicode.
  for (const auto& [k, v] : t.strings) d[py::str(k)] = np.attr("array")(v);
  return d;
}

py::dict run(haptic_vk::Model& model, const py::object& video, const py::object& boxes, const py::object& intrinsics,
             const std::string& uplift, std::optional<int> window, float box_scale, const std::string& smoothing,
             bool skip_bad_images, double fps, const std::string& detector_model, const py::object& detector_models,
             int max_hands, int palm_batch, const py::object& progress, double min_track_frames) {
  haptic_vk::RunOptions o;
  VideoArg v = video_arg(video, fps);
  if (boxes.is_none()) {
  } else if (py::isinstance<py::dict>(boxes)) {
    o.boxes_json = py::str(py::module_::import("json").attr("dumps")(boxes)).cast<std::string>();
  } else if (is_path(boxes)) {
    o.boxes = fspath(boxes);
  } else {
    throw haptic_vk::InputError("boxes: expected a path, the boxes JSON as a dict, or None (detect the hands), got " +
                                py::str(py::type::of(boxes).attr("__name__")).cast<std::string>());
  }
  set_intrinsics(o, intrinsics);
  o.uplift = uplift;
  o.window = window;
  o.box_scale = box_scale;
  o.min_track_frames = min_track_frames;
  o.smoothing = smoothing;
  o.skip_bad_images = skip_bad_images;
  o.detector = detect_options(detector_model, detector_models, max_hands, palm_batch);
  PyProgress p(progress);
  o.progress = p.fn();
  haptic_vk::RunOutput out = released(p, [&] { return v.path ? model.run(*v.path, o) : model.run(v.view, o); });
  py::dict d;
  for (haptic_vk::Track& t : out.tracks) {
    const std::string id = t.id;
    d[py::str(id)] = track_dict(std::move(t));
  }
  return d;
}

py::dict forward(haptic_vk::Model& model, const py::object& img, const py::object& orig_img) {
  const HeldView a = held_view(img, "img"), b = held_view(orig_img, "orig_img");
  PyProgress p{py::none()};
  return to_numpy(released(p, [&] { return model.forward(a.view, b.view); }));
}

py::dict mano(const py::object& mano_file, const py::object& global_orient, const py::object& hand_pose,
              const py::object& betas, const std::string& backend) {
  const std::string file = fspath(mano_file);
  const HeldView g = held_view(global_orient, "global_orient"), h = held_view(hand_pose, "hand_pose"),
                 b = held_view(betas, "betas");
  PyProgress p{py::none()};
  return to_numpy(released(p, [&] { return haptic_vk::mano(file, g.view, h.view, b.view, backend); }));
}

py::dict detect(const py::object& video, const std::string& backend, std::optional<int> device,
                const std::string& model, const py::object& models_dir, int max_hands, int palm_batch, double fps,
                const py::object& progress) {
  VideoArg v = video_arg(video, fps);
  haptic_vk::DetectOptions o = detect_options(model, models_dir, max_hands, palm_batch);
  PyProgress p(progress);
  o.progress = p.fn();
  const int dev = device.value_or(-1);
  haptic_vk::Detection r = released(p, [&] {
    return v.path ? haptic_vk::detect(*v.path, o, backend, dev) : haptic_vk::detect(v.view, o, backend, dev);
  });
  return py::dict("boxes"_a = json_loads(r.boxes_json), "keypoints"_a = json_loads(r.keypoints_json),
                  "frames"_a = r.frames, "palm_frames"_a = r.palm_frames, "hand_frames"_a = r.hand_frames,
                  "tracks"_a = r.tracks);
}

// One side of evaluate() given as dicts: {track id: {name: array}} (Model.run's result), or
// one track's {name: array}. Text arrays (the npz's "side") are left out, as `haptic eval`
// skips the npz's strings.
using TrackDicts = std::vector<std::pair<std::string, py::dict>>;

TrackDicts track_dicts(const py::dict& d) {
  TrackDicts out;
  const bool one_track = d.contains("joints") && !py::isinstance<py::dict>(d["joints"]);
  if (one_track) return {{"", d}};
  for (auto item : d) {
    const std::string id = py::str(item.first).cast<std::string>();
    if (!py::isinstance<py::dict>(item.second))
      throw haptic_vk::InputError("track '" + id + "': expected a dict of arrays (as Model.run gives per track)");
    out.emplace_back(id, py::reinterpret_borrow<py::dict>(item.second));
  }
  return out;
}

py::object evaluate(const py::object& pred, const py::object& gt, int64_t clip, const std::string& units) {
  PyProgress none{py::none()};
  if (is_path(pred) && is_path(gt)) {
    const std::string p = fspath(pred), g = fspath(gt);
    return json_loads(released(none, [&] { return haptic_vk::evaluate(p, g, clip, units); }));
  }
  if (!py::isinstance<py::dict>(pred) || !py::isinstance<py::dict>(gt))
    throw haptic_vk::InputError("evaluate: expected pred and gt both paths (as `haptic eval` takes) or both dicts "
                                "of arrays (as Model.run gives)");
  TrackDicts p = track_dicts(pred), g = track_dicts(gt);
  // A lone track on one side goes with the other side's only track (or both are called "track").
  if (p.size() == 1 && p[0].first.empty()) p[0].first = g.size() == 1 && !g[0].first.empty() ? g[0].first : "track";
  if (g.size() == 1 && g[0].first.empty()) g[0].first = p.size() == 1 ? p[0].first : "track";
  // `held` keeps the (possibly converted) arrays alive; the views point into their buffers.
  std::vector<HeldView> held;
  std::map<std::string, haptic_vk::TrackArrays> pv, gv;
  for (auto* side : {&p, &g})
    for (const auto& [id, d] : *side)
      for (auto item : d) {
        const std::string name = py::str(item.first).cast<std::string>();
        HeldView h = held_view(item.second, name.c_str());
        const char kind = py::str(h.array.dtype().attr("kind")).cast<std::string>()[0];
        if (kind == 'U' || kind == 'S') continue;
        (side == &p ? pv : gv)[id][name] = h.view;
        held.push_back(std::move(h));
      }
  return json_loads(released(none, [&] { return haptic_vk::evaluate(pv, gv, clip, units); }));
}

py::list devices(std::optional<int> device) {
  std::vector<haptic_vk::Device> ds;
  {
    py::gil_scoped_release release;
    ds = haptic_vk::devices(device.value_or(-1));
  }
  py::list out;
  for (const haptic_vk::Device& d : ds)
    out.append(py::dict("index"_a = d.index, "name"_a = d.name, "type"_a = d.type, "driver"_a = d.driver,
                        "api_version"_a = py::make_tuple(d.api_major, d.api_minor, d.api_patch),
                        "storage_16bit"_a = d.storage_16bit, "shader_float16"_a = d.shader_float16,
                        "cooperative_matrix"_a = d.cooperative_matrix, "coop_matmul_f16"_a = d.coop_matmul_f16,
                        "subgroup_size"_a = d.subgroup_size, "max_shared_memory"_a = d.max_shared_memory,
                        "max_workgroup_invocations"_a = d.max_workgroup_invocations,
                        "device_local_bytes"_a = d.device_local_bytes, "host_bytes"_a = d.host_bytes,
                        "max_storage_buffer_range"_a = d.max_storage_buffer_range, "timestamps"_a = d.timestamps,
                        "chosen"_a = d.chosen));
  return out;
}

std::unique_ptr<haptic_vk::Model> make_model(const py::object& weights, const py::object& mano_file,
                                             const std::string& backend, std::optional<int> device, bool f16,
                                             const std::string& precision) {
  haptic_vk::ModelOptions o;
  o.weights = fspath(weights);
  if (!mano_file.is_none()) o.mano = fspath(mano_file);
  o.backend = backend;
  o.device = device.value_or(-1);
  o.f16 = f16;
  o.precision = precision;
  py::gil_scoped_release release;
  return std::make_unique<haptic_vk::Model>(o);
}

}  // namespace

PYBIND11_MODULE(haptic_vk, m) {
  m.doc() = "haptic-vk: 4D hand trajectories (HaPTIC) from monocular video on Vulkan or the CPU";
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const haptic_vk::InputError& e) {
      PyErr_SetString(PyExc_ValueError, e.what());
    }
  });

  m.def("devices", &devices, "device"_a = py::none(),
        "The Vulkan devices as dicts (index, name, type, driver, ..., chosen: the one a run uses).");

  py::class_<haptic_vk::Model>(m, "Model", "A HaPTIC network and hand model, loaded once.")
      .def(py::init(&make_model), "weights"_a, "mano"_a = py::none(), "backend"_a = "auto",
           "device"_a = py::none(), "f16"_a = false, "precision"_a = "f32",
           "Loads the weights (.safetensors of `haptic convert`) and the hand model (mano: a MANO "
           "file; None: the weights' own) on backend 'auto', 'vulkan' or 'cpu'; precision 'f32', "
           "'f16' (Vulkan), 'bf16' (cpu) or 'auto' as `--precision` (f16=True: precision 'f16').")
      .def_property_readonly("backend", &haptic_vk::Model::backend)
      .def_property_readonly("precision", &haptic_vk::Model::precision)
      .def_property_readonly("precision_choice", &haptic_vk::Model::precision_choice)
      .def_property_readonly("device_name", &haptic_vk::Model::device_name)
      .def_property_readonly("weights_hash", &haptic_vk::Model::weights_hash)
      .def_property_readonly("num_frames", &haptic_vk::Model::num_frames)
      .def("run", &run, "video"_a, "boxes"_a = py::none(), "intrinsics"_a = py::none(), "uplift"_a = "haptic",
           "window"_a = py::none(), "box_scale"_a = 1.0f, "smoothing"_a = "official", "skip_bad_images"_a = false,
           "fps"_a = 30.0, "detector_model"_a = "full", "detector_models"_a = py::none(), "max_hands"_a = 2,
           "palm_batch"_a = 0, "progress"_a = py::none(), "min_track_frames"_a = 0.5,
           "`haptic run` without files. video: a path, or frames (T, H, W, 3) uint8 RGB; boxes: a path, "
           "the boxes JSON as a dict, or None (the hand tracker finds them); intrinsics: a dict of "
           "fx, fy, cx, cy or a tuple (fx, fy, cx, cy); min_track_frames: the fraction of frames a track "
           "needs its own box in (--min-track-frames). Returns {track id: {npz key: array}}, the keys "
           "and dtypes of <track>.npz. progress(stage, done, total) is called as frames are done.")
      .def("forward", &forward, "img"_a, "orig_img"_a,
           "`haptic forward`: the network on img and orig_img, float32 (B, T, 3, 256, 256); a dict "
           "of its outputs.");

  m.def("mano", &mano, "mano"_a, "global_orient"_a, "hand_pose"_a, "betas"_a, "backend"_a = "auto",
        "`haptic mano`: vertices (N, 778, 3) and joints (N, 21, 3) of a hand model file for "
        "global_orient (N, 1, 3, 3), hand_pose (N, 15, 3, 3) and betas (N, 10).");
  m.def("detect", &detect, "video"_a, "backend"_a = "auto", "device"_a = py::none(), "model"_a = "full",
        "models_dir"_a = py::none(), "max_hands"_a = 2, "palm_batch"_a = 0, "fps"_a = 30.0,
        "progress"_a = py::none(),
        "`haptic detect` without files: {'boxes': the boxes.json document (give it to Model.run), "
        "'keypoints': keypoints.json, 'frames', 'palm_frames', 'hand_frames', 'tracks'}.");
  m.def("evaluate", &evaluate, "pred"_a, "gt"_a, "clip"_a = 60, "units"_a = "mm",
        "`haptic eval --json` as a dict: pred a <track>.npz or run folder, gt an npz or folder; or "
        "both as dicts of arrays: {track id: {name: array}} as Model.run gives, or one track's "
        "{name: array} (called 'track' in the result).");
}
