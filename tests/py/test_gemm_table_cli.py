"""The CPU path's GEMM table (model/ref/gemm_table.h, issue 17) from the command line: a first
CPU run measures the libraries for each of its product shapes and writes the table; `haptic
devices` lists it; a second run takes every choice from the file (it is left as it was) and gives
bit-identical outputs; each library forced with HAPTIC_CPU_GEMM gives the same trajectories within
float rounding; a bad HAPTIC_CPU_GEMM is one clear error with no outputs."""
import glob
import json
import os
import subprocess
import sys
import tempfile

import numpy as np

from checks import check, exit_status

BIN = os.environ.get("HAPTIC_BIN")
if not BIN or not os.path.exists(BIN):
    print("SKIP: HAPTIC_BIN is not set (the haptic program is not built)")
    sys.exit(77)

work = tempfile.mkdtemp(prefix="haptic_gemm_table_")
table = os.path.join(work, "gemm.json")


def env_with(gemm=None):
    env = dict(os.environ)
    env["HAPTIC_GEMM_TABLE"] = table
    env.pop("HAPTIC_CPU_GEMM", None)
    if gemm:
        env["HAPTIC_CPU_GEMM"] = gemm
    return env


def demo(name, gemm=None):
    out = os.path.join(work, name)
    p = subprocess.run([BIN, "demo", "--frames", "8", "--no-videos", "-q", "--backend", "cpu", "--out", out],
                       capture_output=True, text=True, env=env_with(gemm), timeout=900)
    print(f"--- demo {name} (HAPTIC_CPU_GEMM={gemm}): exit {p.returncode}\n{p.stderr[-2000:]}")
    return p, out


def arrays(folder):
    res = {}
    for f in sorted(glob.glob(os.path.join(folder, "*.npz"))):
        with np.load(f) as z:
            for k in z.files:
                if z[k].dtype.kind == "f":
                    res[(os.path.basename(f), k)] = z[k]
    return res


p, first = demo("first")
check(p.returncode == 0, "a CPU demo runs with a fresh table")
check(os.path.exists(table), "it writes the table file")
t = json.load(open(table)) if os.path.exists(table) else {"shapes": {}}
check(len(t["shapes"]) >= 4, f"one entry per product shape: {sorted(t['shapes'])}")
libs = set()
for key, e in t["shapes"].items():
    libs |= set(e["gflops"])
    # The fastest, or within the 5 % by which another must beat the one before it in the list
    # (OpenBLAS first) to take its place (model/ref/gemm_table.cpp).
    g = e["gflops"]
    check(e["backend"] in g and g[e["backend"]] * 1.05 >= max(g.values()),
          f"{key}: the pick ({e['backend']}) is the fastest measured, within 5 %")
check({"openblas", "onednn", "eigen"} <= libs, f"the libraries measured: {sorted(libs)}")
small = [k for k, e in t["shapes"].items() if "blis" not in e["gflops"]]
check(all(len(t["shapes"][k]["gflops"]) == len(libs) - 1 for k in small) if "blis" in libs else True,
      f"small products (one thread) are measured without BLIS: {small[:4]}")

p = subprocess.run([BIN, "devices"], capture_output=True, text=True, env=env_with(), timeout=600)
print(p.stdout[-3000:])
check(p.returncode == 0 and "cpu path: GEMM per shape from OpenBLAS" in p.stdout, "devices names the libraries")
# The device self-check's CPU twins may add their own shapes first.
after = json.load(open(table))["shapes"] if os.path.exists(table) else {}
check(f"GEMM table {table}: {len(after)} shapes" in p.stdout and set(t["shapes"]) <= set(after),
      "devices lists the table")
check(all(f"  {k} " in p.stdout and f" {after[k]['backend']} " in p.stdout for k in after),
      "with each shape's pick")
before = open(table).read() if os.path.exists(table) else ""

p, second = demo("second")
check(p.returncode == 0, "a second run")
check(open(table).read() == before, "the second run measures nothing: the file is unchanged")
a, b = arrays(first), arrays(second)
check(a and a.keys() == b.keys() and all(np.array_equal(a[k], b[k]) for k in a),
      "the same choices give bit-identical outputs")

# Two float32 summation orders differ by ≤ K·u relative per product (K ≤ 5120 here: 6e-4); the
# demo's trajectories (metres) pass through ~40 such layers of a small random network and stay
# within 0.1 mm on every library.
for lib in sorted(libs):
    p, out = demo(lib, lib)
    check(p.returncode == 0, f"HAPTIC_CPU_GEMM={lib} runs")
    c = arrays(out)
    joints = [k for k in a if k[1] in ("joints", "pred_cam_t", "transl")]
    worst = max((float(np.max(np.abs(a[k].astype(np.float64) - c[k]))) for k in joints if k in c), default=None)
    check(worst is not None and worst < 1e-4, f"{lib}: joints within 0.1 mm of the table's run (max {worst})")

p = subprocess.run([BIN, "devices"], capture_output=True, text=True, env=env_with("eigen"), timeout=600)
check(p.returncode == 0 and "(HAPTIC_CPU_GEMM)" in p.stdout and "cpu path: Eigen" in p.stdout,
      "devices shows a forced library")

p, out = demo("bogus", "cublas")
check(p.returncode != 0, "an unknown HAPTIC_CPU_GEMM fails")
check("HAPTIC_CPU_GEMM='cublas': expected auto, openblas, blis, onednn or eigen" in p.stderr,
      "with one error naming the variable and what was expected")
check(not glob.glob(os.path.join(out, "*.npz")), "and no outputs")

sys.exit(exit_status())
