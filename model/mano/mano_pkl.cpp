// The official MANO_RIGHT.pkl (SPEC §2, issue 4): a Python 2 pickle of numpy arrays, chumpy
// objects and a scipy CSC matrix, read through the restricted unpickler as inert data. Only
// the data-holding classes below may appear; anything else refuses the file.
#include "model/io/npz.h"
#include "model/io/pickle.h"
#include "model/mano/mano_model.h"

#include <algorithm>
#include <cstring>
#include <fstream>
#include <iterator>
#include <set>

namespace haptic {

namespace {

using pickle::Kind;
using pickle::Value;

struct Nd {
  std::vector<int64_t> shape;
  std::vector<double> v;  // C order; every MANO array fits a double exactly
  bool integer = false;
};

// Shapes come from the file: -1 when the element count overflows or passes 2^40, which no
// hand model comes near, so that no product below can overflow.
int64_t numel(const std::vector<int64_t>& s) {
  int64_t n = 1;
  for (int64_t d : s) {
    if (d != 0 && n > (int64_t{1} << 40) / d) return -1;
    n *= d;
  }
  return n;
}

// A dense matrix built from a sparse one takes rows * cols doubles, however few the stored
// values: bound it (MANO's J_regressor is 16 x 778).
constexpr int64_t kMaxDense = int64_t{1} << 26;

class Reader {
 public:
  explicit Reader(std::string where) : where_(std::move(where)) {}

  [[noreturn]] void fail(const std::string& field, const std::string& msg) const {
    throw InputError(where_ + ": '" + field + "': " + msg);
  }

  int64_t as_int(const Value* x, const std::string& field) const {
    if (x && x->kind == Kind::Int) return x->i;
    if (x && x->kind == Kind::Bool) return x->b;
    fail(field, "expected an integer, got " + (x ? x->describe() : std::string("nothing")));
  }

  std::vector<int64_t> as_shape(const Value* x, const std::string& field) const {
    if (x && (x->kind == Kind::Tuple || x->kind == Kind::List)) {
      std::vector<int64_t> s;
      for (const Value* d : x->items) {
        int64_t n = as_int(d, field);
        if (n < 0) fail(field, "negative extent in a shape");
        s.push_back(n);
      }
      return s;
    }
    if (x && x->kind == Kind::Int) return {x->i};
    // chumpy keeps preferred_shape as whatever it was given, sometimes an array.
    Nd nd = array(x, field);
    std::vector<int64_t> s;
    for (double d : nd.v) {
      if (!(d >= 0 && d <= double(int64_t{1} << 40) && d == double(int64_t(d))))
        fail(field, "shape entry " + std::to_string(d) + " is not a plausible extent");
      s.push_back(static_cast<int64_t>(d));
    }
    return s;
  }

  // Any value that stands for an array: numpy ndarray, chumpy Ch / Select, scipy CSC.
  Nd array(const Value* x, const std::string& field, int depth = 0) const {
    if (!x) fail(field, "missing");
    // Memo references let one object be reached many times (Select of Select of ...), so
    // both the depth and the total work are bounded; a real model nests two levels.
    if (depth > 8) fail(field, "objects nested too deeply");
    if (++visits_ > 4096) fail(field, "too many array objects (shared references?)");
    if (x->kind != Kind::Object)
      fail(field, "expected an array (numpy, chumpy or scipy sparse), got " + x->describe());
    if (x->s == "numpy.core.multiarray._reconstruct") return ndarray(x, field);
    if (x->s == "chumpy.ch.Ch") {
      const Value* xs = x->state ? x->state->get("x") : nullptr;
      if (!xs) fail(field, "chumpy Ch without 'x' in its state");
      return array(xs, field, depth + 1);
    }
    if (x->s == "chumpy.reordering.Select") return select(x, field, depth);
    if (x->s == "scipy.sparse.csc.csc_matrix") return csc(x, field, depth);
    fail(field, "expected an array, got an object of " + x->s);
  }

 private:
  Nd ndarray(const Value* x, const std::string& field) const {
    const Value* a = x->args;
    if (!a || a->items.empty() || a->items[0]->kind != Kind::Global || a->items[0]->s != "numpy.ndarray")
      fail(field, "numpy _reconstruct is allowed only with numpy.ndarray as its class");
    const Value* st = x->state;
    if (!st || st->kind != Kind::Tuple || (st->items.size() != 5 && st->items.size() != 4))
      fail(field, "numpy array state is not (version, shape, dtype, fortran, data)");
    const size_t o = st->items.size() == 5 ? 1 : 0;
    Nd nd;
    nd.shape = as_shape(st->items[o], field);
    const Value* dt = st->items[o + 1];
    if (!dt || dt->kind != Kind::Object || dt->s != "numpy.dtype" || !dt->args || dt->args->items.empty() ||
        !dt->args->items[0]->is_str())
      fail(field, "numpy array without a numpy.dtype");
    const std::string descr = dt->args->items[0]->text();
    char order = '<';
    if (dt->state && dt->state->kind == Kind::Tuple && dt->state->items.size() > 1 &&
        dt->state->items[1]->is_str() && !dt->state->items[1]->text().empty())
      order = dt->state->items[1]->text()[0];
    const bool fortran = as_int(st->items[o + 2], field) != 0;
    const Value* raw = st->items[o + 3];
    if (!raw || (raw->kind != Kind::Str && raw->kind != Kind::Bytes))
      fail(field, "numpy array data is a " + (raw ? raw->describe() : std::string("nothing")) +
                      ", expected raw bytes");
    if (raw->kind == Kind::Str && !raw->latin1)
      fail(field, "numpy array data is text, expected a Python 2 byte string");
    const std::string& b = raw->s;

    size_t size = 0;
    char kind = 0;
    if (descr.size() == 2 && std::strchr("fiub", descr[0]) && descr[1] >= '1' && descr[1] <= '8') {
      kind = descr[0];
      size = size_t(descr[1] - '0');
    } else if (descr == "bool" || descr == "?") {
      kind = 'b';
      size = 1;
    }
    const bool ok = (kind == 'f' && (size == 4 || size == 8)) ||
                    ((kind == 'i' || kind == 'u') && (size == 1 || size == 2 || size == 4 || size == 8)) ||
                    (kind == 'b' && size == 1);
    if (!ok) fail(field, "numpy dtype '" + descr + "' is not a plain number type");
    const int64_t n = numel(nd.shape);
    if (n < 0) fail(field, "numpy array shape " + shape_str(nd.shape) + " is implausibly large");
    if (b.size() != size_t(n) * size)
      fail(field, "numpy array data holds " + std::to_string(b.size()) + " bytes, expected " +
                      std::to_string(n * size) + " for shape " + shape_str(nd.shape) + " of " + descr);
    nd.integer = kind != 'f';
    nd.v.resize(n);
    const bool swap = order == '>';
    for (int64_t i = 0; i < n; ++i) {
      unsigned char e[8];
      std::memcpy(e, b.data() + i * size, size);
      if (swap) std::reverse(e, e + size);
      double val = 0;
      if (kind == 'f' && size == 4) { float f; std::memcpy(&f, e, 4); val = f; }
      else if (kind == 'f') std::memcpy(&val, e, 8);
      else if (kind == 'i' && size == 1) { int8_t q; std::memcpy(&q, e, 1); val = q; }
      else if (kind == 'i' && size == 2) { int16_t q; std::memcpy(&q, e, 2); val = q; }
      else if (kind == 'i' && size == 4) { int32_t q; std::memcpy(&q, e, 4); val = q; }
      else if (kind == 'i') { int64_t q; std::memcpy(&q, e, 8); val = double(q); }
      else if (size == 1) val = e[0];
      else if (size == 2) { uint16_t q; std::memcpy(&q, e, 2); val = q; }
      else if (size == 4) { uint32_t q; std::memcpy(&q, e, 4); val = q; }
      else { uint64_t q; std::memcpy(&q, e, 8); val = double(q); }
      nd.v[i] = val;
    }
    if (fortran && nd.shape.size() > 1) {
      // Column-major data: element (i0..ik) sits at i0 + s0*(i1 + s1*(...)).
      std::vector<double> c(n);
      const size_t r = nd.shape.size();
      std::vector<int64_t> idx(r, 0);
      for (int64_t lin = 0; lin < n; ++lin) {
        int64_t f = 0, mul = 1;
        for (size_t k = 0; k < r; ++k) { f += idx[k] * mul; mul *= nd.shape[k]; }
        c[lin] = nd.v[f];
        for (int k = int(r) - 1; k >= 0; --k) {
          if (++idx[k] < nd.shape[k]) break;
          idx[k] = 0;
        }
      }
      nd.v = std::move(c);
    }
    return nd;
  }

  // chumpy's Select: a.x.ravel()[idxs].reshape(preferred_shape); `a` may hold more values than
  // are selected, so its own shape says nothing about the result.
  Nd select(const Value* x, const std::string& field, int depth) const {
    if (!x->state) fail(field, "chumpy Select without state");
    Nd a = array(x->state->get("a"), field + ".a", depth + 1);
    Nd idx = array(x->state->get("idxs"), field + ".idxs", depth + 1);
    Nd out;
    const Value* ps = x->state->get("preferred_shape");
    out.shape = ps ? as_shape(ps, field + ".preferred_shape") : std::vector<int64_t>{int64_t(idx.v.size())};
    if (numel(out.shape) < 0 || numel(out.shape) != int64_t(idx.v.size()))
      fail(field, "chumpy Select picks " + std::to_string(idx.v.size()) +
                      " values, which do not fill preferred_shape " + shape_str(out.shape));
    out.integer = a.integer;
    out.v.resize(idx.v.size());
    for (size_t i = 0; i < idx.v.size(); ++i) {
      const double k = idx.v[i];
      if (!(k >= 0 && k < double(a.v.size())))
        fail(field, "chumpy Select index " + std::to_string(k) + " outside the " +
                        std::to_string(a.v.size()) + " values of its source");
      out.v[i] = a.v[static_cast<size_t>(k)];
    }
    return out;
  }

  Nd csc(const Value* x, const std::string& field, int depth) const {
    const Value* st = x->state;
    if (!st) fail(field, "scipy csc_matrix without state");
    std::vector<int64_t> shape = as_shape(st->get("_shape"), field + "._shape");
    if (shape.size() != 2) fail(field, "scipy csc_matrix _shape is " + shape_str(shape) + ", expected 2-D");
    Nd data = array(st->get("data"), field + ".data", depth + 1);
    Nd ind = array(st->get("indices"), field + ".indices", depth + 1);
    Nd ptr = array(st->get("indptr"), field + ".indptr", depth + 1);
    const int64_t rows = shape[0], cols = shape[1];
    if (numel(shape) < 0 || numel(shape) > kMaxDense)
      fail(field, "scipy csc_matrix of shape " + shape_str(shape) + " is too large for a dense hand-model array");
    if (int64_t(ptr.v.size()) != cols + 1)
      fail(field, "scipy csc_matrix indptr has " + std::to_string(ptr.v.size()) + " entries, expected " +
                      std::to_string(cols + 1));
    if (ind.v.size() != data.v.size())
      fail(field, "scipy csc_matrix indices and data differ in length");
    Nd out;
    out.shape = shape;
    out.v.assign(size_t(rows * cols), 0.0);
    for (int64_t c = 0; c < cols; ++c) {
      const double b = ptr.v[c], e = ptr.v[c + 1];
      if (!(b >= 0 && b <= e && e <= double(data.v.size())))
        fail(field, "scipy csc_matrix indptr is not a non-decreasing range into data");
      for (int64_t k = int64_t(b); k < int64_t(e); ++k) {
        const double r = ind.v[k];
        if (!(r >= 0 && r < double(rows)))
          fail(field, "scipy csc_matrix row index " + std::to_string(r) + " outside " + std::to_string(rows));
        out.v[size_t(int64_t(r) * cols + c)] += data.v[k];
      }
    }
    return out;
  }

  std::string where_;
  mutable int visits_ = 0;
};

bool allowed(const std::string& module, const std::string& name) {
  static const std::set<std::string> ok = {
      "numpy.core.multiarray._reconstruct", "numpy.ndarray",       "numpy.dtype",
      "chumpy.ch.Ch",                       "chumpy.reordering.Select",
      "scipy.sparse.csc.csc_matrix",
      "builtins.set",  // __builtin__.set in the Python 2 file: chumpy's _dirty_vars
  };
  return ok.count(module + "." + name) != 0;
}

}  // namespace

ManoModel load_mano_pkl(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path + ": cannot open the MANO pickle");
  std::vector<uint8_t> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  return load_mano_pkl_bytes(bytes.data(), bytes.size(), path);
}

ManoModel load_mano_pkl_bytes(const uint8_t* data, size_t size, const std::string& path) {
  pickle::Policy policy;
  policy.allow = allowed;
  policy.refusal_hint = "a MANO pickle holds only numpy, chumpy and scipy.sparse data";
  pickle::Tree tree = pickle::unpickle(data, size, policy, path);
  const Value* root = tree.root();
  if (!root || root->kind != Kind::Dict)
    throw InputError(path + ": a MANO pickle holds a dict, got " + (root ? root->describe() : std::string("nothing")));

  Reader rd(path);
  auto need = [&](const char* key) {
    const Value* v = root->get(key);
    if (!v) throw InputError(path + ": missing '" + std::string(key) + "' (expected a MANO model pickle)");
    return rd.array(v, key);
  };
  auto to_array = [](const Nd& nd) {
    if (!nd.integer) return Array::f64(nd.shape, nd.v);
    return Array::i64(nd.shape, std::vector<int64_t>(nd.v.begin(), nd.v.end()));
  };

  ArrayMap a;
  a["v_template"] = to_array(need("v_template"));
  a["shapedirs"] = to_array(need("shapedirs"));
  a["posedirs"] = to_array(need("posedirs"));
  a["J_regressor"] = to_array(need("J_regressor"));
  a["lbs_weights"] = to_array(need("weights"));
  a["faces"] = to_array(need("f"));

  // kintree_table: row 0 the parent of the joint named in row 1; the root's parent is a
  // sentinel (uint32 -1 in the official file).
  Nd kt = need("kintree_table");
  if (kt.shape.size() != 2 || kt.shape[0] != 2)
    rd.fail("kintree_table", "shape " + shape_str(kt.shape) + ", expected (2, J)");
  const int64_t J = kt.shape[1];
  std::vector<int64_t> parents(J, -2);
  for (int64_t k = 0; k < J; ++k) {
    const double id = kt.v[J + k], par = kt.v[k];
    if (!(id >= 0 && id < double(J)) || parents[int64_t(id)] != -2)
      rd.fail("kintree_table", "row 1 must list each joint 0.." + std::to_string(J - 1) + " once");
    const bool sentinel = par == 4294967295.0 || par == -1.0 || par == 18446744073709551615.0;
    if (k == 0 ? !sentinel : !(par >= 0 && par < double(J)))
      rd.fail("kintree_table", k == 0 ? "the root's parent must be the sentinel -1 (4294967295)"
                                      : "parent " + std::to_string(par) + " is not a joint");
    parents[int64_t(id)] = sentinel ? -1 : int64_t(par);
  }
  a["parents"] = Array::i64({J}, parents);
  return mano_from_arrays(a, "", path + " (MANO pickle)");
}

}  // namespace haptic
