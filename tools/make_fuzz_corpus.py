#!/usr/bin/python3
"""Writes the seed corpora of the fuzz targets (tests/fuzz/corpus/<target>/): small valid files
of every format, in the variants the parsers handle (protocols, dtypes, byte orders, Fortran
order, stored and deflated zips, views of storages). Each seed is at most a few KB.
Seeds named refused_* are well-formed files the parser must refuse (unsupported dtypes).
Run with Debian's python3 (torch, numpy):  /usr/bin/python3 tools/make_fuzz_corpus.py"""
import collections
import io
import json
import os
import pickle
import struct
import sys
import zipfile

import numpy as np
import torch

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(ROOT, "tests", "py"))
import make_mano_pkl  # noqa: E402
import safetensors_file  # noqa: E402

OUT = os.path.join(ROOT, "tests", "fuzz", "corpus")


def put(target, name, data):
    d = os.path.join(OUT, target)
    os.makedirs(d, exist_ok=True)
    assert len(data) <= 8192, (target, name, len(data))
    with open(os.path.join(d, name), "wb") as f:
        f.write(data)


def npy_bytes(a, fortran=False):
    buf = io.BytesIO()
    np.save(buf, np.asfortranarray(a) if fortran else a)
    return buf.getvalue()


def safetensors_bytes(tensors, metadata=None):
    os.makedirs(OUT, exist_ok=True)
    path = os.path.join(OUT, ".tmp.safetensors")
    safetensors_file.write(path, tensors, metadata)
    data = open(path, "rb").read()
    os.remove(path)
    return data


def npz_bytes(arrays, compress):
    buf = io.BytesIO()
    (np.savez_compressed if compress else np.savez)(buf, **arrays)
    return buf.getvalue()


def tiny_mano():
    """A valid hand model: V=6 vertices, J=3 joints, 2 shape components, 2 faces."""
    rng = np.random.default_rng(3)
    V, J, nb = 6, 3, 2
    w = rng.random((V, J)) + 0.1
    jr = rng.random((J, V)) + 0.1
    return {
        "v_template": rng.normal(size=(V, 3)).astype(np.float32),
        "shapedirs": rng.normal(size=(V, 3, nb)).astype(np.float32) * 0.01,
        "posedirs": rng.normal(size=(9 * (J - 1), V * 3)).astype(np.float32) * 0.01,
        "J_regressor": (jr / jr.sum(1, keepdims=True)).astype(np.float32),
        "lbs_weights": (w / w.sum(1, keepdims=True)).astype(np.float32),
        "parents": np.array([-1, 0, 1], np.int64),
        "faces_tensor": np.array([[0, 1, 2], [3, 4, 5]], np.int64),
        "extra_joints_idxs": np.array([5], np.int64),
        "joint_map": np.array([0, 1, 2, 3], np.int64),
    }


def torch_zip(obj):
    buf = io.BytesIO()
    torch.save(obj, buf)
    return buf.getvalue()


def data_pkl(zip_bytes):
    z = zipfile.ZipFile(io.BytesIO(zip_bytes))
    return z.read([n for n in z.namelist() if n.endswith("/data.pkl")][0])


def main():
    # safetensors
    put("safetensors", "f32_meta", safetensors_bytes(
        {"a": np.arange(6, dtype=np.float32).reshape(2, 3), "b": np.array([1, 2], np.int64)},
        {"format": "pt", "haptic_config": "{}"}))
    put("safetensors", "dtypes", safetensors_bytes(
        {"h": np.ones(4, np.float16), "u": np.arange(3, dtype=np.uint8), "t": np.array([True, False]),
         "e": np.zeros((0, 3), np.float32), "s": np.float64(2.5).reshape(())}))
    # npy
    put("npy", "f32", npy_bytes(np.arange(6, dtype=np.float32).reshape(2, 3)))
    put("npy", "i64_fortran", npy_bytes(np.arange(12, dtype=np.int64).reshape(3, 4), fortran=True))
    put("npy", "f8_big", npy_bytes(np.arange(4, dtype=">f8")))
    put("npy", "bool_0d", npy_bytes(np.array(True)))
    put("npy", "refused_u2_3d", npy_bytes(np.arange(8, dtype=np.uint16).reshape(2, 2, 2)))
    put("npy", "refused_text", npy_bytes(np.array("left")))
    # npz
    small = {"a": np.arange(6, dtype=np.float32).reshape(2, 3), "side": np.array("right"),
             "i": np.array([1, 2, 3], np.int32)}
    put("npz", "stored", npz_bytes(small, False))
    put("npz", "deflated", npz_bytes(small, True))
    # pickles, every protocol, with the containers and scalars the unpickler builds
    value = {"ints": [0, 1, -1, 255, 65535, 2**31, -2**63, 2**63 - 1], "f": 1.5, "s": "héllo",
             "b": b"\x00\x01", "t": (1, (2, 3)), "set": {1, 2}, "fs": frozenset([3]),
             "none": None, "bool": [True, False], "od": collections.OrderedDict(a=1)}
    value["shared"] = value["t"]
    for proto in range(6):
        put("pickle", f"proto{proto}", pickle.dumps(value, protocol=proto))
    put("pickle", "py2_mano_like", make_mano_pkl.dumps({"x": np.arange(3.0), "s": "ascii"}))
    # MANO pickle, safetensors and npz
    m = tiny_mano()
    md = make_mano_pkl.mano_dict(m)
    md["hands_components"] = md["hands_components"][:2, :2]  # unread; kept small
    pkl = make_mano_pkl.dumps(md)
    put("mano_pkl", "tiny", pkl)
    put("mano", "tiny.pkl", pkl)
    put("mano", "tiny.safetensors", safetensors_bytes({"mano." + k: v for k, v in m.items()}))
    fixture_names = dict(m)
    fixture_names["faces"] = fixture_names.pop("faces_tensor")
    fixture_names["fingertip_vertex_ids"] = fixture_names.pop("extra_joints_idxs")
    put("mano", "tiny.npz", npz_bytes(fixture_names, True))
    # checkpoints: storage 0 holds 16 float32 (64 bytes), storage 1 64 float32 (256 bytes),
    # as the checkpoint_pickle target's zip provides them
    a = torch.arange(16, dtype=torch.float32)
    b = torch.zeros(8, 8)
    sd = collections.OrderedDict(a=a, b=b, bt=b.t(), col=b[:, 1], tail=a[4:],
                                 p=torch.nn.Parameter(a.view(4, 4)))
    ck = torch_zip({"state_dict": sd, "epoch": 3,
                    "hyper_parameters": {"cfg": {"MODEL": {"NUM_FRAMES": 16,
                                                           "BACKBONE": {"VIT": {"num_heads": 4}}}}}})
    put("checkpoint", "lightning", ck)
    put("checkpoint", "bare", torch_zip(collections.OrderedDict(w=torch.ones(2, 2, dtype=torch.float16))))
    put("checkpoint_pickle", "lightning", data_pkl(ck))
    put("checkpoint_pickle", "bare", data_pkl(torch_zip(collections.OrderedDict(
        w=torch.zeros(32, dtype=torch.float16), x=torch.zeros(4, 8, dtype=torch.int64)))))
    # boxes
    put("boxes_json", "two_tracks", json.dumps({
        "tracks": [{"id": "right_0", "side": "right", "boxes": [[10, 20, 110, 140], None, [12.5, 21, 111, 141]]},
                   {"id": 7, "side": "left", "boxes": [None, [300, 200, 380, 290], None]}],
        "intrinsics": {"fx": 1000, "cx": 320, "cy": 240}}).encode())
    put("boxes_json", "minimal", b'{"tracks": [{"id": "a", "side": "LEFT", "boxes": [[0, 0, 1, 1]]}]}')
    put("boxes_csv", "header", b"frame,track,side,x1,y1,x2,y2\n0,a,right,10,20,110,140\n"
        b"2,a,right,11,21,111,141\n1,b,left,300,200,380,290\n")
    put("boxes_csv", "no_header", b"# comment\n0, h1 ,left,1.5,2.5,30,40\r\n\n3,h1,left,1e1,2,30,40\n")
    # keypoints for refine: 21 points per frame, null frames and null points
    pts = [[10.0 + i, 20.5 - i, 0.9 if i % 3 else 0.0] for i in range(21)]
    put("keypoints_json", "two_tracks", json.dumps({"tracks": {
        "right_0": [pts, None, [None if i == 4 else p for i, p in enumerate(pts)]],
        "7": [None, [[0, 0, 0]] * 21]}}).encode())
    put("keypoints_json", "minimal", json.dumps({"tracks": {"a": [[[1, 2, 1]] * 21]}}).encode())


if __name__ == "__main__":
    main()
