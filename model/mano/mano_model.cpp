#include "model/mano/mano_model.h"

#include "model/io/npz.h"
#include "model/io/safetensors.h"

#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>

namespace haptic {

namespace {

std::string err_prefix(const ManoModel& m) { return m.source.empty() ? "MANO model" : m.source; }

std::vector<int32_t> to_i32(const Array& a, const std::string& where, const std::string& key) {
  std::vector<int64_t> v;
  try {
    v = a.to_i64();
  } catch (const InputError& e) {
    throw InputError(where + ": '" + key + "' holds " + e.what());
  }
  std::vector<int32_t> r(v.size());
  for (size_t i = 0; i < v.size(); ++i) {
    // The official pickle's kintree_table keeps the root's parent as uint32 -1.
    int64_t x = v[i] == 4294967295LL ? -1 : v[i];
    if (x < -1 || x > INT32_MAX)
      throw InputError(where + ": '" + key + "' holds " + std::to_string(v[i]) +
                       ", expected a vertex or joint index");
    r[i] = static_cast<int32_t>(x);
  }
  return r;
}

const Array* find_first(const ArrayMap& m, const std::string& prefix,
                        std::initializer_list<const char*> keys, std::string* found = nullptr) {
  for (const char* k : keys) {
    auto it = m.find(prefix + k);
    if (it != m.end()) {
      if (found) *found = prefix + k;
      return &it->second;
    }
  }
  return nullptr;
}

std::string fmt(double x) {
  char b[32];
  std::snprintf(b, sizeof b, "%.6g", x);
  return b;
}

}  // namespace

const std::vector<int32_t>& mano_default_fingertips() {
  static const std::vector<int32_t> v{744, 320, 443, 554, 671};
  return v;
}

const std::vector<int32_t>& mano_default_joint_map() {
  static const std::vector<int32_t> v{0, 13, 14, 15, 16, 1, 2, 3, 17, 4, 5,
                                      6, 18, 10, 11, 12, 19, 7, 8, 9, 20};
  return v;
}

void ManoModel::validate() const {
  const std::string w = err_prefix(*this);
  auto need = [&](bool ok, const std::string& msg) {
    if (!ok) throw InputError(w + ": " + msg);
  };
  need(V > 0 && J > 0, "empty model (V=" + std::to_string(V) + ", J=" + std::to_string(J) + ")");
  need(v_template.size() == size_t(V) * 3, "v_template must be (V, 3)");
  need(shapedirs.size() == size_t(V) * 3 * nb, "shapedirs must be (V, 3, nb) = (" +
                                                   std::to_string(V) + ", 3, " +
                                                   std::to_string(nb) + ")");
  need(posedirs.size() == size_t(P()) * V * 3,
       "posedirs must be (9*(J-1), V*3) = (" + std::to_string(P()) + ", " +
           std::to_string(V * 3) + ")");
  need(J_regressor.size() == size_t(J) * V, "J_regressor must be (J, V) = (" +
                                                std::to_string(J) + ", " + std::to_string(V) + ")");
  need(lbs_weights.size() == size_t(V) * J, "lbs_weights must be (V, J) = (" +
                                                std::to_string(V) + ", " + std::to_string(J) + ")");
  need(parents.size() == size_t(J), "parents must have J = " + std::to_string(J) + " entries");
  need(faces.size() == size_t(F) * 3, "faces must be (F, 3)");
  for (auto* arr : {&v_template, &shapedirs, &posedirs, &J_regressor, &lbs_weights})
    for (float x : *arr) need(std::isfinite(x), "holds a non-finite value");

  need(parents[0] == -1, "parents[0] must be -1 (the root), got " + std::to_string(parents[0]));
  for (int j = 1; j < J; ++j)
    need(parents[j] >= 0 && parents[j] < j,
         "parents[" + std::to_string(j) + "] = " + std::to_string(parents[j]) +
             ", expected a joint index in [0, " + std::to_string(j) +
             ") (parents come before children)");

  for (int v = 0; v < V; ++v) {
    double s = 0;
    for (int j = 0; j < J; ++j) s += lbs_weights[size_t(v) * J + j];
    need(std::abs(s - 1.0) <= 1e-4, "lbs_weights row " + std::to_string(v) + " sums to " +
                                        fmt(s) + ", expected 1 (within 1e-4)");
  }
  for (int j = 0; j < J; ++j) {
    double s = 0;
    for (int v = 0; v < V; ++v) s += J_regressor[size_t(j) * V + v];
    need(std::abs(s - 1.0) <= 1e-4, "J_regressor row " + std::to_string(j) + " sums to " +
                                        fmt(s) + ", expected 1 (within 1e-4)");
  }
  for (size_t i = 0; i < faces.size(); ++i)
    need(faces[i] >= 0 && faces[i] < V, "faces[" + std::to_string(i / 3) + "] holds vertex " +
                                            std::to_string(faces[i]) + ", expected < V = " +
                                            std::to_string(V));
  for (size_t i = 0; i < fingertips.size(); ++i)
    need(fingertips[i] >= 0 && fingertips[i] < V,
         "fingertip id " + std::to_string(fingertips[i]) + " out of range, expected < V = " +
             std::to_string(V));
  const int n_ext = J + static_cast<int>(fingertips.size());
  for (size_t i = 0; i < joint_map.size(); ++i)
    need(joint_map[i] >= 0 && joint_map[i] < n_ext,
         "joint_map[" + std::to_string(i) + "] = " + std::to_string(joint_map[i]) +
             ", expected < J + fingertips = " + std::to_string(n_ext));
}

ArrayMap ManoModel::to_arrays(const std::string& prefix) const {
  auto ints = [](const std::vector<int32_t>& v) { return std::vector<int64_t>(v.begin(), v.end()); };
  ArrayMap m;
  m[prefix + "v_template"] = Array::f32({V, 3}, v_template);
  m[prefix + "shapedirs"] = Array::f32({V, 3, nb}, shapedirs);
  m[prefix + "posedirs"] = Array::f32({P(), int64_t(V) * 3}, posedirs);
  m[prefix + "J_regressor"] = Array::f32({J, V}, J_regressor);
  m[prefix + "lbs_weights"] = Array::f32({V, J}, lbs_weights);
  m[prefix + "parents"] = Array::i64({J}, ints(parents));
  m[prefix + "faces_tensor"] = Array::i64({F, 3}, ints(faces));
  m[prefix + "extra_joints_idxs"] = Array::i64({int64_t(fingertips.size())}, ints(fingertips));
  m[prefix + "joint_map"] = Array::i64({int64_t(joint_map.size())}, ints(joint_map));
  return m;
}

ManoModel mano_from_arrays(const ArrayMap& a, const std::string& prefix, const std::string& where) {
  ManoModel m;
  m.source = where;
  const Array& vt = require(a, prefix + "v_template", {-1, 3}, where);
  m.V = static_cast<int>(vt.dim(0));
  m.v_template = vt.to_f32();

  const Array& jr = require(a, prefix + "J_regressor", {-1, m.V}, where);
  m.J = static_cast<int>(jr.dim(0));
  m.J_regressor = jr.to_f32();

  const Array& sd = require(a, prefix + "shapedirs", {m.V, 3, -1}, where);
  m.nb = static_cast<int>(sd.dim(2));
  m.shapedirs = sd.to_f32();

  const int P = 9 * (m.J - 1);
  std::string pd_key = prefix + "posedirs";
  const Array& pd = require(a, pd_key, where);
  if (pd.shape == std::vector<int64_t>{P, int64_t(m.V) * 3}) {
    m.posedirs = pd.to_f32();
  } else if (pd.shape == std::vector<int64_t>{m.V, 3, P}) {
    // MANO's own layout: (V, 3, P) read as (V*3, P), transposed.
    std::vector<float> src = pd.to_f32();
    m.posedirs.resize(src.size());
    const size_t C = size_t(m.V) * 3;
    for (size_t c = 0; c < C; ++c)
      for (int p = 0; p < P; ++p) m.posedirs[size_t(p) * C + c] = src[c * P + p];
  } else {
    throw InputError(where + ": '" + pd_key + "' has shape " + pd.shape_str() + ", expected (" +
                     std::to_string(P) + ", " + std::to_string(m.V * 3) + ") or (" +
                     std::to_string(m.V) + ", 3, " + std::to_string(P) + ")");
  }

  m.lbs_weights = require(a, prefix + "lbs_weights", {m.V, m.J}, where).to_f32();
  m.parents = to_i32(require(a, prefix + "parents", {m.J}, where), where, prefix + "parents");

  std::string fk;
  const Array* f = find_first(a, prefix, {"faces_tensor", "faces"}, &fk);
  if (!f) throw InputError(where + ": missing array '" + prefix + "faces_tensor' (or '" + prefix + "faces')");
  if (f->shape.size() != 2 || f->dim(1) != 3)
    throw InputError(where + ": '" + fk + "' has shape " + f->shape_str() + ", expected (F, 3)");
  m.F = static_cast<int>(f->dim(0));
  m.faces = to_i32(*f, where, fk);

  std::string tk;
  const Array* tips = find_first(
      a, prefix, {"extra_joints_idxs", "fingertip_vertex_ids", "vertex_joint_selector.extra_joints_idxs"}, &tk);
  const bool mano_topology = m.J == 16 && m.V == 778;
  if (tips) {
    if (tips->shape.size() != 1)
      throw InputError(where + ": '" + tk + "' has shape " + tips->shape_str() + ", expected (n,)");
    m.fingertips = to_i32(*tips, where, tk);
  } else if (mano_topology) {
    m.fingertips = mano_default_fingertips();
  }

  std::string mk;
  const Array* map = find_first(a, prefix, {"joint_map", "openpose_map"}, &mk);
  if (map) {
    if (map->shape.size() != 1)
      throw InputError(where + ": '" + mk + "' has shape " + map->shape_str() + ", expected (n,)");
    m.joint_map = to_i32(*map, where, mk);
  } else if (mano_topology && m.fingertips.size() == 5) {
    m.joint_map = mano_default_joint_map();
  } else {
    for (int k = 0; k < m.J + int(m.fingertips.size()); ++k) m.joint_map.push_back(k);
  }
  m.validate();
  return m;
}

namespace {

enum class Kind { Safetensors, Npz, Pickle, Unknown };

Kind sniff(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path + ": cannot open the hand-model file");
  unsigned char h[9] = {};
  in.read(reinterpret_cast<char*>(h), 9);
  const auto got = in.gcount();
  if (got >= 4 && h[0] == 'P' && h[1] == 'K' && h[2] == 3 && h[3] == 4) return Kind::Npz;
  if (got >= 2 && h[0] == 0x80 && h[1] >= 2 && h[1] <= 5) return Kind::Pickle;
  if (got >= 9) {
    uint64_t n = 0;
    for (int i = 7; i >= 0; --i) n = (n << 8) | h[i];
    if (n > 1 && n < (uint64_t(1) << 32) && h[8] == '{') return Kind::Safetensors;
  }
  return Kind::Unknown;
}

std::string pick_prefix(const ArrayMap& m) {
  return m.count("mano.v_template") ? "mano." : "";
}

}  // namespace

ManoModel load_mano(const std::string& path) {
  switch (sniff(path)) {
    case Kind::Safetensors: {
      Safetensors st = read_safetensors(path);
      return mano_from_arrays(st.tensors, pick_prefix(st.tensors), path);
    }
    case Kind::Npz: {
      ArrayMap m = read_npz(path);
      return mano_from_arrays(m, pick_prefix(m), path);
    }
    case Kind::Pickle:
      return load_mano_pkl(path);
    case Kind::Unknown:
      break;
  }
  throw InputError(path + ": not a hand model: expected a safetensors file with mano.* tensors, "
                   "an npz like mano_synth.npz, or a MANO pickle (protocol 2)");
}

}  // namespace haptic
