"""Two runs of the same input on the same device give bit-identical outputs (issue 8): `haptic
demo --frames 16 --no-videos` twice per backend, every npz file compared byte for byte (zip
members carry one fixed time) and, to say what differs where one does, every array in it. The
CPU path runs its reductions under OpenMP; the Vulkan path on whatever device the loader picks."""
import glob
import os
import subprocess
import sys
import tempfile

import numpy as np

BIN = os.environ.get("HAPTIC_BIN")
if not BIN or not os.path.exists(BIN):
    print("SKIP: HAPTIC_BIN is not set (the haptic program is not built)")
    sys.exit(77)

work = tempfile.mkdtemp(prefix="haptic_determinism_")


def run(backend, k, threads=None):
    out = os.path.join(work, f"{backend}_{k}")
    env = dict(os.environ)
    if threads:
        env["OMP_NUM_THREADS"] = str(threads)
    p = subprocess.run([BIN, "demo", "--frames", "16", "--no-videos", "-q", "--backend", backend, "--out", out],
                       capture_output=True, text=True, env=env, timeout=1200)
    if p.returncode != 0:
        print(f"haptic demo --backend {backend} failed ({p.returncode}):\n{p.stderr}")
        sys.exit(1)
    return out


def npz_files(folder):
    return sorted(glob.glob(os.path.join(folder, "**", "*.npz"), recursive=True))


def file_bytes(folder):
    res = {}
    for f in npz_files(folder):
        with open(f, "rb") as fh:
            res[os.path.relpath(f, folder)] = fh.read()
    return res


def arrays(folder):
    res = {}
    for f in npz_files(folder):
        with np.load(f) as z:
            for k in z.files:
                a = z[k]
                res[(os.path.relpath(f, folder), k)] = (a.dtype.str, a.shape, a.tobytes())
    return res


failures = []
for backend, variants in (("cpu", (None, None, 1)), ("vulkan", (None, None))):
    folders = [run(backend, k, t) for k, t in enumerate(variants)]
    runs = [arrays(f) for f in folders]
    ref = runs[0]
    outputs = sorted({f for f, _ in ref if not f.startswith("inputs")})
    if not outputs:
        failures.append(f"{backend}: no output npz files")
    for k, other in enumerate(runs[1:], 1):
        label = f"{backend} run {k}" + (" (OMP_NUM_THREADS=1)" if variants[k] == 1 else "")
        if set(other) != set(ref):
            failures.append(f"{label}: different members: {sorted(set(ref) ^ set(other))}")
            continue
        diff = [key for key in ref if ref[key] != other[key]]
        # Another thread count is a different configuration, not the same run repeated: its
        # differences are reported, not failed.
        informative = variants[k] == 1
        for key in diff if not informative else []:
            a = np.frombuffer(ref[key][2], ref[key][0]) if ref[key][2] else np.zeros(0)
            b = np.frombuffer(other[key][2], other[key][0]) if other[key][2] else np.zeros(0)
            worst = float(np.max(np.abs(a.astype(np.float64) - b.astype(np.float64)))) if a.size == b.size and a.size else "shape"
            failures.append(f"{label}: {key[0]}['{key[1]}'] differs (max |diff| {worst})")
        if not informative and not diff:
            a, b = file_bytes(folders[0]), file_bytes(folders[k])
            differ = sorted(f for f in a if a[f] != b.get(f))
            if differ or set(a) != set(b):
                failures.append(f"{label}: same arrays but the npz files differ byte for byte: {differ[:6]}")
        print(f"{label}: {len(ref)} arrays in {len({f for f, _ in ref})} npz files, "
              f"{len(ref) - len(diff)} identical to run 0" + (f" (differing: {sorted(diff)[:6]})" if diff else ""))

if failures:
    print("FAILED:\n  " + "\n  ".join(failures))
    sys.exit(1)
print("bit-identical")
