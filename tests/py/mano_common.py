"""Shared pieces of the MANO Python tests: locating the programs, the synthetic model, and a
MANO forward written from SPEC §2 (not from any other implementation)."""
import json
import os
import subprocess
import sys

import numpy as np


def skip(reason):
    print("SKIP: " + reason)
    sys.exit(77)


def programs():
    hb = os.environ.get("HAPTIC_BIN")
    build = os.environ.get("HAPTIC_BUILD")
    if not hb or not os.path.exists(hb):
        skip("HAPTIC_BIN not set or missing")
    tool = os.path.join(build or "", "tools", "make_synthetic_mano")
    if not build or not os.path.exists(tool):
        skip("make_synthetic_mano not built (HAPTIC_BUILD/tools)")
    return hb, tool


def read_safetensors(path):
    with open(path, "rb") as f:
        raw = f.read()
    n = int.from_bytes(raw[:8], "little")
    header = json.loads(raw[8:8 + n])
    dt = {"F32": np.float32, "F64": np.float64, "I64": np.int64, "I32": np.int32, "F16": np.float16}
    out = {}
    for k, v in header.items():
        if k == "__metadata__":
            continue
        b, e = v["data_offsets"]
        out[k] = np.frombuffer(raw[8 + n + b:8 + n + e], dtype=dt[v["dtype"]]).reshape(v["shape"])
    return out


def synthetic_model(tool, folder, seed=0):
    path = os.path.join(folder, "synth_%d.safetensors" % seed)
    subprocess.run([tool, "--seed", str(seed), "--out", path], check=True)
    t = read_safetensors(path)
    return path, {k[len("mano."):]: v for k, v in t.items()}


def run_mano(hb, model, inputs, folder, name="out", backend="cpu"):
    inp = os.path.join(folder, name + "_in.npz")
    out = os.path.join(folder, name + "_out.npz")
    np.savez(inp, **inputs)
    r = subprocess.run([hb, "mano", "--mano", model, "--inputs", inp, "--out", out, "--backend", backend],
                       capture_output=True, text=True)
    if r.returncode != 0:
        raise RuntimeError("haptic mano failed: " + r.stderr)
    d = np.load(out)
    return {k: d[k] for k in d.files}


def random_inputs(rng, n, nb=10):
    """Random rotations (axis-angle up to pi) and betas ~ N(0, 1), float32 like the engine's input."""
    aa = rng.normal(size=(n, 16, 3))
    aa *= (rng.uniform(0, np.pi, size=(n, 16, 1)) / np.linalg.norm(aa, axis=-1, keepdims=True))
    theta = np.linalg.norm(aa, axis=-1, keepdims=True)[..., None]
    k = aa / np.linalg.norm(aa, axis=-1, keepdims=True)
    K = np.zeros((n, 16, 3, 3))
    K[..., 0, 1], K[..., 0, 2], K[..., 1, 2] = -k[..., 2], k[..., 1], -k[..., 0]
    K = K - np.swapaxes(K, -1, -2)
    R = np.eye(3) + np.sin(theta) * K + (1 - np.cos(theta)) * (K @ K)
    R = R.astype(np.float32)
    betas = rng.normal(size=(n, nb)).astype(np.float32)
    return {"global_orient": R[:, :1], "hand_pose": R[:, 1:], "betas": betas}


def mano_forward_torch(m, R, betas):
    """SPEC §2 in float64 torch. m: dict of arrays (checkpoint names); R (N,16,3,3); betas (N,nb)."""
    import torch
    t = lambda a: torch.tensor(np.array(a), dtype=torch.float64)
    vt, sd, pd = t(m["v_template"]), t(m["shapedirs"]), t(m["posedirs"])
    jr, w = t(m["J_regressor"]), t(m["lbs_weights"])
    parents = [int(p) for p in m["parents"]]
    R, b = t(R), t(betas)
    N, J = R.shape[0], R.shape[1]
    v_shaped = vt[None] + torch.einsum("vcb,nb->nvc", sd, b)
    Jr = torch.einsum("jv,nvc->njc", jr, v_shaped)
    feat = (R[:, 1:] - torch.eye(3, dtype=torch.float64)).reshape(N, -1)
    v_posed = v_shaped + (feat @ pd).reshape(N, -1, 3)
    G = []
    for j in range(J):
        L = torch.zeros(N, 4, 4, dtype=torch.float64)
        L[:, :3, :3] = R[:, j]
        L[:, :3, 3] = Jr[:, j] if parents[j] < 0 else Jr[:, j] - Jr[:, parents[j]]
        L[:, 3, 3] = 1
        G.append(L if parents[j] < 0 else G[parents[j]] @ L)
    G = torch.stack(G, 1)
    A = G.clone()
    A[:, :, :3, 3] = G[:, :, :3, 3] - torch.einsum("njrc,njc->njr", G[:, :, :3, :3], Jr)
    T = torch.einsum("vj,njrc->nvrc", w, A)
    vh = torch.cat([v_posed, torch.ones_like(v_posed[..., :1])], -1)
    verts = torch.einsum("nvrc,nvc->nvr", T, vh)[..., :3]
    j16 = G[:, :, :3, 3]
    ext = torch.cat([j16, verts[:, torch.tensor(np.array(m["extra_joints_idxs"]), dtype=torch.long)]], 1)
    joints = ext[:, torch.tensor(np.array(m["joint_map"]), dtype=torch.long)]
    return verts.numpy(), joints.numpy()
