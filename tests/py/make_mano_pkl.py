"""Writes a hand model as a MANO_RIGHT.pkl-structured Python 2 pickle (protocol 2): numpy
arrays, chumpy Ch / Select objects and a scipy CSC J_regressor, with Python 2 byte strings.
The classes are stand-ins registered under the real module names, so the file names exactly
the globals the official file does; nothing here needs chumpy or scipy. Test-only."""
import io
import os
import pickle
import struct
import sys
import types

import numpy as np


def _module(name):
    m = sys.modules.get(name)
    if m is None:
        m = types.ModuleType(name)
        m.__path__ = []  # a package, so its submodules import
        sys.modules[name] = m
        if "." in name:
            parent, _, leaf = name.rpartition(".")
            setattr(_module(parent), leaf, m)
    return m


def _fake_class(module, name):
    mod = _module(module)
    if hasattr(mod, name):
        return getattr(mod, name)
    cls = type(name, (object,), {})
    cls.__module__ = module
    cls.__qualname__ = name
    setattr(mod, name, cls)
    return cls


Ch = _fake_class("chumpy.ch", "Ch")
Select = _fake_class("chumpy.reordering", "Select")
csc_matrix = _fake_class("scipy.sparse.csc", "csc_matrix")


class Evil(object):
    """Pickles as a call of os.system (for the refusal test; never unpickled)."""

    def __reduce__(self):
        return (os.system, ("echo should-never-run",))


class Py2Pickler(pickle._Pickler):
    """Protocol 2 as Python 2 writes it: bytes and ASCII text become Python 2 `str`
    (BINSTRING), not Python 3's _codecs.encode calls."""
    dispatch = pickle._Pickler.dispatch.copy()

    def _py2str(self, obj, b):
        if len(b) < 256:
            self.write(pickle.SHORT_BINSTRING + bytes([len(b)]) + b)
        else:
            self.write(pickle.BINSTRING + struct.pack("<i", len(b)) + b)
        self.memoize(obj)

    def save_bytes_py2(self, obj):
        self._py2str(obj, obj)

    def save_str_py2(self, obj):
        try:
            b = obj.encode("ascii")
        except UnicodeEncodeError:
            return pickle._Pickler.save_str(self, obj)
        self._py2str(obj, b)

    dispatch[bytes] = save_bytes_py2
    dispatch[str] = save_str_py2


def ch(x):
    o = Ch()
    o.__dict__.update({"x": np.asarray(x, np.float64), "_dirty_vars": set(), "_depends_on_deps": {}})
    return o


def select(full, rng):
    """A Select whose source holds more values than it picks (so reshaping `x` alone is wrong)."""
    flat = np.asarray(full, np.float64).ravel()
    extra = rng.normal(size=flat.size // 3 + 7)
    src = np.concatenate([extra, flat])
    perm = rng.permutation(src.size)
    inv = np.empty_like(perm)
    inv[perm] = np.arange(perm.size)
    a = ch(src[perm])
    idxs = inv[extra.size + np.arange(flat.size)].astype(np.int64)
    o = Select()
    o.__dict__.update({"a": a, "idxs": idxs, "preferred_shape": tuple(full.shape), "_dirty_vars": set()})
    return o


def csc(dense):
    dense = np.asarray(dense, np.float64)
    rows, cols = dense.shape
    data, indices, indptr = [], [], [0]
    for c in range(cols):
        nz = np.nonzero(dense[:, c])[0]
        indices.extend(nz.tolist())
        data.extend(dense[nz, c].tolist())
        indptr.append(len(indices))
    o = csc_matrix()
    o.__dict__.update({"_shape": (rows, cols), "data": np.array(data), "indices": np.array(indices, np.int32),
                       "indptr": np.array(indptr, np.int32), "format": "csc", "maxprint": 50})
    return o


def mano_dict(m, seed=0):
    """MANO_RIGHT.pkl's structure from a model in checkpoint names (v_template, shapedirs,
    posedirs (P, V*3), J_regressor, lbs_weights, parents, faces_tensor)."""
    rng = np.random.default_rng(seed)
    V = m["v_template"].shape[0]
    P = m["posedirs"].shape[0]
    parents = np.asarray(m["parents"], np.int64).copy()
    parents[0] = 4294967295
    kintree = np.stack([parents, np.arange(parents.size)]).astype(np.int64)
    return {
        "v_template": ch(m["v_template"]),
        "shapedirs": select(np.asarray(m["shapedirs"], np.float64), rng),
        "posedirs": np.asarray(m["posedirs"], np.float64).T.reshape(V, 3, P),
        "J_regressor": csc(m["J_regressor"]),
        "weights": ch(m["lbs_weights"]),
        "kintree_table": kintree,
        "f": np.asarray(m["faces_tensor"]).astype(np.uint32),
        "J": ch(np.asarray(m["J_regressor"], np.float64) @ np.asarray(m["v_template"], np.float64)),
        "bs_style": "lbs",
        "bs_type": "lrotmin",
        "hands_components": rng.normal(size=(45, 45)),
        "hands_mean": np.zeros(45),
    }


def dumps(obj):
    buf = io.BytesIO()
    Py2Pickler(buf, protocol=2).dump(obj)
    return buf.getvalue()


def write(path, obj):
    with open(path, "wb") as f:
        f.write(dumps(obj))
