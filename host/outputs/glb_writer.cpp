#include "host/outputs/glb_writer.h"

#include "host/camera/world_frame.h"
#include "host/outputs/gltf.h"
#include "host/outputs/overlay_video.h"
#include "host/outputs/rasterizer.h"
#include "host/outputs/track_files.h"
#include "model/io/array.h"
#include "model/io/atomic_file.h"

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <sstream>

namespace haptic {

namespace {

// Appends accessors, each with its own buffer view, to one binary buffer.
class GltfBuilder {
 public:
  explicit GltfBuilder(tinygltf::Model& m) : m_(m) { m_.buffers.emplace_back(); }

  int add(const void* data, size_t bytes, int component, int type, size_t count, int target,
          std::vector<double> mn = {}, std::vector<double> mx = {}) {
    auto& buf = m_.buffers[0].data;
    // Every component here is 4 bytes, and glTF wants views aligned to their component size.
    buf.resize((buf.size() + 3) & ~size_t(3));
    tinygltf::BufferView view;
    view.buffer = 0;
    view.byteOffset = buf.size();
    view.byteLength = bytes;
    view.target = target;
    const auto* p = static_cast<const unsigned char*>(data);
    buf.insert(buf.end(), p, p + bytes);
    m_.bufferViews.push_back(view);
    tinygltf::Accessor a;
    a.bufferView = int(m_.bufferViews.size() - 1);
    a.byteOffset = 0;
    a.componentType = component;
    a.count = count;
    a.type = type;
    a.minValues = std::move(mn);
    a.maxValues = std::move(mx);
    m_.accessors.push_back(a);
    return int(m_.accessors.size() - 1);
  }

  int add_vec3(const std::vector<float>& v, int target, bool bounds) {
    std::vector<double> mn, mx;
    if (bounds) {
      mn.assign(3, INFINITY), mx.assign(3, -INFINITY);
      for (size_t i = 0; i < v.size(); ++i)
        mn[i % 3] = std::min(mn[i % 3], double(v[i])), mx[i % 3] = std::max(mx[i % 3], double(v[i]));
    }
    return add(v.data(), v.size() * 4, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC3,
               v.size() / 3, target, mn, mx);
  }

  // Animation inputs (times) need their min and max; outputs do not.
  int add_scalars(const std::vector<float>& v, bool bounds) {
    std::vector<double> mn, mx;
    if (bounds && !v.empty()) {
      mn = {*std::min_element(v.begin(), v.end())};
      mx = {*std::max_element(v.begin(), v.end())};
    }
    return add(v.data(), v.size() * 4, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_SCALAR,
               v.size(), 0, mn, mx);
  }

 private:
  tinygltf::Model& m_;
};

}  // namespace

void write_track_glb(const std::string& path, const TrackResult& t, float fps,
                     const GlbOptions& options) {
  check_track_result(t, path);
  if (!(fps > 0) || !std::isfinite(fps))
    throw InputError(path + ": frame rate " + std::to_string(fps) + ", expected > 0");
  if (options.max_targets_per_mesh < 1)
    throw std::invalid_argument(path + ": max_targets_per_mesh must be at least 1");
  std::vector<int> frames;  // the valid frames, in order
  for (int f = 0; f < t.frames; ++f)
    if (t.valid[f]) frames.push_back(f);
  if (frames.empty()) throw InputError(path + ": track '" + t.id + "' has no frame with a result");

  const int V = t.V;
  const int64_t F = int64_t(t.faces.size() / 3);
  // Frame f is shown from (f - 1/2) / fps to (f + 1/2) / fps: a viewer that samples at exactly
  // f / fps then gets frame f, whatever the float rounding of the key times.
  const auto time_of = [&](int f) { return f == 0 ? 0.f : (float(f) - 0.5f) / fps; };

  tinygltf::Model m;
  m.asset.version = "2.0";
  m.asset.generator = "haptic-vk";
  GltfBuilder b(m);

  std::vector<uint32_t> idx(t.faces.begin(), t.faces.end());
  const int indices = b.add(idx.data(), idx.size() * 4, TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT,
                            TINYGLTF_TYPE_SCALAR, idx.size(), TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER,
                            {double(*std::min_element(idx.begin(), idx.end()))},
                            {double(*std::max_element(idx.begin(), idx.end()))});

  tinygltf::Material mat;
  mat.name = "hand";
  const cv::Vec3f c = track_color(0);  // BGR
  mat.pbrMetallicRoughness.baseColorFactor = {c[2] / 255.0, c[1] / 255.0, c[0] / 255.0, 1.0};
  mat.pbrMetallicRoughness.metallicFactor = 0.0;
  mat.pbrMetallicRoughness.roughnessFactor = 0.8;
  // MANO's own mesh is open at the wrist; two-sided keeps its inside from showing as a hole.
  mat.doubleSided = true;
  m.materials.push_back(mat);

  // Per valid frame: glTF-space positions (the world frame) and normals.
  const std::vector<float> world = world_points(t, t.vertices, size_t(V));
  const auto frame_geometry = [&](int f, std::vector<float>& pos, std::vector<float>& nrm) {
    pos.resize(size_t(V) * 3);
    const float* src = &world[size_t(f) * V * 3];
    for (int i = 0; i < V; ++i) {
      pos[i * 3] = src[i * 3];
      pos[i * 3 + 1] = -src[i * 3 + 1];
      pos[i * 3 + 2] = -src[i * 3 + 2];
    }
    nrm = vertex_normals(pos.data(), V, t.faces.data(), F);
  };

  tinygltf::Animation anim;
  anim.name = "trajectory";
  const float t_end = (float(t.frames) - 0.5f) / fps;
  const int chunk = options.max_targets_per_mesh;
  const int n_chunks = int((frames.size() + chunk - 1) / chunk);
  for (int ci = 0; ci < n_chunks; ++ci) {
    const size_t first = size_t(ci) * chunk, last = std::min(frames.size(), first + chunk);
    const int N = int(last - first);
    std::vector<float> base_pos, base_nrm, pos, nrm;
    frame_geometry(frames[first], base_pos, base_nrm);
    tinygltf::Primitive prim;
    prim.mode = TINYGLTF_MODE_TRIANGLES;
    prim.indices = indices;
    prim.material = 0;
    prim.attributes["POSITION"] = b.add_vec3(base_pos, TINYGLTF_TARGET_ARRAY_BUFFER, true);
    prim.attributes["NORMAL"] = b.add_vec3(base_nrm, TINYGLTF_TARGET_ARRAY_BUFFER, false);
    tinygltf::Value::Array names;
    for (size_t k = first; k < last; ++k) {
      frame_geometry(frames[k], pos, nrm);
      for (size_t i = 0; i < pos.size(); ++i) pos[i] -= base_pos[i], nrm[i] -= base_nrm[i];
      std::map<std::string, int> target;
      target["POSITION"] = b.add_vec3(pos, TINYGLTF_TARGET_ARRAY_BUFFER, true);
      target["NORMAL"] = b.add_vec3(nrm, TINYGLTF_TARGET_ARRAY_BUFFER, false);
      prim.targets.push_back(std::move(target));
      char name[32];
      std::snprintf(name, sizeof(name), "frame_%05d", frames[k]);
      names.emplace_back(std::string(name));
    }
    tinygltf::Mesh mesh;
    mesh.name = t.id + (n_chunks > 1 ? "_" + std::to_string(ci) : "");
    mesh.primitives.push_back(std::move(prim));
    mesh.weights.assign(N, 0.0);
    // Blender and three.js name shape keys / morph targets from this.
    tinygltf::Value::Object extras;
    extras["targetNames"] = tinygltf::Value(names);
    mesh.extras = tinygltf::Value(extras);
    m.meshes.push_back(std::move(mesh));

    tinygltf::Node node;
    node.name = m.meshes.back().name;
    node.mesh = int(m.meshes.size() - 1);
    // Without the animation (a static viewer) the first chunk shows its first frame.
    node.scale = ci == 0 ? std::vector<double>{1, 1, 1} : std::vector<double>{0, 0, 0};
    m.nodes.push_back(node);
    const int node_id = int(m.nodes.size() - 1);

    // Weights: one key per frame of this chunk, one-hot, held until the next key.
    std::vector<float> wt, wv(size_t(N) * N, 0.f);
    for (int k = 0; k < N; ++k) {
      wt.push_back(time_of(frames[first + k]));
      wv[size_t(k) * N + k] = 1.f;
    }
    if (wt.back() < t_end) {
      wt.push_back(t_end);
      wv.insert(wv.end(), wv.end() - N, wv.end());
    }
    // Scale: a key wherever this chunk's visibility changes, plus both ends.
    std::vector<float> st, sv;
    int prev = -1;
    for (int f = 0; f <= t.frames; ++f) {
      const bool end = f == t.frames;
      const bool vis = !end ? t.valid[f] && f >= frames[first] && f <= frames[last - 1] : prev == 1;
      if (int(vis) != prev || end) {
        st.push_back(end ? t_end : time_of(f));
        const float s = vis ? 1.f : 0.f;
        sv.insert(sv.end(), {s, s, s});
        prev = int(vis);
      }
    }
    tinygltf::AnimationSampler ws, ss;
    ws.input = b.add_scalars(wt, true);
    ws.output = b.add_scalars(wv, false);
    ws.interpolation = "STEP";
    ss.input = b.add_scalars(st, true);
    ss.output = b.add(sv.data(), sv.size() * 4, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC3,
                      sv.size() / 3, 0);
    ss.interpolation = "STEP";
    anim.samplers.push_back(ws);
    anim.samplers.push_back(ss);
    tinygltf::AnimationChannel wc, sc;
    wc.sampler = int(anim.samplers.size() - 2);
    wc.target_node = node_id;
    wc.target_path = "weights";
    sc.sampler = int(anim.samplers.size() - 1);
    sc.target_node = node_id;
    sc.target_path = "scale";
    anim.channels.push_back(wc);
    anim.channels.push_back(sc);
  }
  // The video's camera: glTF cameras look along -z with y up, as our converted space does, so the
  // camera node's transform is G world_T_cam G with G = diag(1, -1, -1) (OpenCV <-> glTF axes,
  // its own inverse): camera-local glTF coordinates -> OpenCV camera -> OpenCV world -> glTF world.
  const Eigen::Matrix4d G = Eigen::Vector4d(1, -1, -1, 1).asDiagonal();
  const auto node_pose = [&](int f, Eigen::Quaterniond& q, Eigen::Vector3d& p) {
    const Eigen::Matrix4d n = G * invert_rigid(track_cam_T_world(t, f)) * G;
    q = Eigen::Quaterniond(Eigen::Matrix3d(n.topLeftCorner<3, 3>())).normalized();
    p = n.topRightCorner<3, 1>();
  };
  const bool moving = track_camera_moves(t);
  tinygltf::Node cam_node;
  cam_node.name = "video_camera";
  cam_node.camera = 0;
  {
    // Without the animation (a static viewer) the camera stands where it was at frame 0.
    Eigen::Quaterniond q;
    Eigen::Vector3d p;
    node_pose(0, q, p);
    if (!t.cam_T_world.empty()) {
      cam_node.rotation = {q.x(), q.y(), q.z(), q.w()};
      cam_node.translation = {p.x(), p.y(), p.z()};
    }
  }
  const int cam_node_id = int(m.nodes.size());
  if (moving) {
    // One key per frame (the camera is known on every frame, with or without a hand), held
    // like the meshes' so frame f's camera shows from (f - 1/2) / fps.
    std::vector<float> ct, cr, cp;
    Eigen::Quaterniond prev = Eigen::Quaterniond::Identity();
    for (int f = 0; f < t.frames; ++f) {
      Eigen::Quaterniond q;
      Eigen::Vector3d p;
      node_pose(f, q, p);
      if (f > 0 && q.dot(prev) < 0) q.coeffs() *= -1;  // the same rotation, the short way round
      prev = q;
      ct.push_back(time_of(f));
      cr.insert(cr.end(), {float(q.x()), float(q.y()), float(q.z()), float(q.w())});
      cp.insert(cp.end(), {float(p.x()), float(p.y()), float(p.z())});
    }
    if (ct.back() < t_end) {
      ct.push_back(t_end);
      cr.insert(cr.end(), cr.end() - 4, cr.end());
      cp.insert(cp.end(), cp.end() - 3, cp.end());
    }
    tinygltf::AnimationSampler rs, ps;
    rs.input = ps.input = b.add_scalars(ct, true);
    rs.output = b.add(cr.data(), cr.size() * 4, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC4, cr.size() / 4, 0);
    ps.output = b.add(cp.data(), cp.size() * 4, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC3, cp.size() / 3, 0);
    rs.interpolation = ps.interpolation = "STEP";
    anim.samplers.push_back(rs);
    anim.samplers.push_back(ps);
    tinygltf::AnimationChannel rc, pc;
    rc.sampler = int(anim.samplers.size() - 2);
    rc.target_node = cam_node_id;
    rc.target_path = "rotation";
    pc.sampler = int(anim.samplers.size() - 1);
    pc.target_node = cam_node_id;
    pc.target_path = "translation";
    anim.channels.push_back(rc);
    anim.channels.push_back(pc);
  }
  m.animations.push_back(std::move(anim));

  tinygltf::Camera cam;
  cam.type = "perspective";
  cam.name = "video_camera";
  const double fx = t.intr.fx > 0 ? t.intr.fx : 1000.0;
  const double cx = t.intr.cx > 0 ? t.intr.cx : 500.0, cy = t.intr.cy > 0 ? t.intr.cy : 500.0;
  cam.perspective.yfov = 2.0 * std::atan(cy / fx);
  cam.perspective.aspectRatio = cx / cy;
  cam.perspective.znear = 0.01;
  cam.perspective.zfar = 100.0;
  m.cameras.push_back(cam);
  m.nodes.push_back(cam_node);

  tinygltf::Scene scene;
  scene.name = t.id;
  for (int i = 0; i < int(m.nodes.size()); ++i) scene.nodes.push_back(i);
  m.scenes.push_back(scene);
  m.defaultScene = 0;
  m.buffers[0].data.resize((m.buffers[0].data.size() + 3) & ~size_t(3));

  std::ostringstream out;
  tinygltf::TinyGLTF writer;
  if (!writer.WriteGltfSceneToStream(&m, out, /*prettyPrint=*/false, /*writeBinary=*/true))
    throw InputError(path + ": tinygltf could not serialise the scene");
  const std::string bytes = out.str();
  write_bytes_atomic(path, bytes.data(), bytes.size());
}

}  // namespace haptic
