"""`haptic demo --backend vulkan` matches `--backend cpu` (issue 23's bar): the same 8-frame demo (one
window: SwiftShader takes ~3 min per 16 frames under load) on both, every track's joints and vertices (camera frame, metres) within 1e-5 m, and no Vulkan
validation message (ctest sets HAPTIC_VK_VALIDATE=1). The Vulkan device is whatever the loader
offers: ctest runs this once on the default ICD (lavapipe), once on SwiftShader
(py_test_demo_backends_swiftshader, VK_ICD_FILENAMES), and on lavapipe under the GPU profile and
with every optional feature off (_gpu_profile, _features_off; engine/device_profile.h).

Tolerance: both paths compute in float32 from the same inputs; they differ in summation order
only, measured at ~1e-7 m on lavapipe and SwiftShader. 1e-5 m (0.01 mm) is 100x that and far
below any real mistake (a wrong joint or weight moves points by millimetres)."""
import glob
import json
import os
import subprocess
import sys
import tempfile

import numpy as np

BIN = os.environ.get("HAPTIC_BIN")
if not BIN or not os.path.exists(BIN):
    print("SKIP: HAPTIC_BIN is not set (the haptic program is not built)")
    sys.exit(77)

TOL_M = 1e-5
work = tempfile.mkdtemp(prefix="haptic_demo_backends_")
failures = []


def run(backend):
    out = os.path.join(work, backend)
    p = subprocess.run([BIN, "demo", "--frames", "8", "--no-videos", "-q", "--backend", backend, "--out", out],
                       capture_output=True, text=True, timeout=1200)
    if p.returncode != 0:
        print(f"haptic demo --backend {backend} failed ({p.returncode}):\n{p.stderr}")
        sys.exit(1)
    if "[vulkan validation]" in p.stderr:
        failures.append(f"{backend}: Vulkan validation messages:\n{p.stderr}")
    return out


vk = run("vulkan")
cpu = run("cpu")
with open(os.path.join(vk, "summary.json")) as f:
    summary = json.load(f)
print(f"vulkan run: backend {summary.get('backend')}, device {summary.get('device')}; "
      f"VK_ICD_FILENAMES={os.environ.get('VK_ICD_FILENAMES', '(loader default)')}, "
      f"HAPTIC_VK_PROFILE={os.environ.get('HAPTIC_VK_PROFILE', '')}, HAPTIC_VK_DISABLE={os.environ.get('HAPTIC_VK_DISABLE', '')}")
# Under HAPTIC_VK_PROFILE / HAPTIC_VK_DISABLE (the ctest rows _gpu_profile, _features_off) the
# summary names the profile the numbers came from, so the row cannot pass on the native choices.
for var, word in (("HAPTIC_VK_PROFILE", "gpu"), ("HAPTIC_VK_DISABLE", "off:")):
    if os.environ.get(var) and word not in str(summary.get("device", "")):
        failures.append(f"{var} is set but the summary's device says no profile: {summary.get('device')}")

tracks = sorted(os.path.basename(p) for p in glob.glob(os.path.join(cpu, "*.npz")))
if not tracks:
    failures.append("the CPU demo wrote no track npz")
for name in tracks:
    a, b = np.load(os.path.join(vk, name)), np.load(os.path.join(cpu, name))
    for key in ("joints", "vertices"):
        x, y = a[key].astype(np.float64), b[key].astype(np.float64)
        if x.shape != y.shape:
            failures.append(f"{name} {key}: shapes {x.shape} vs {y.shape}")
            continue
        # Frames without a result are NaN on both or on neither.
        same_gaps = bool((np.isfinite(x) == np.isfinite(y)).all())
        both = np.isfinite(x) & np.isfinite(y)
        d = float(np.abs(x - y)[both].max()) if both.any() else 0.0
        print(f"{name} {key}: max |vulkan - cpu| = {d:.3e} m over {int(both.sum())} values (tolerance {TOL_M:g} m)")
        if not same_gaps or not both.any() or not d <= TOL_M:
            failures.append(f"{name} {key}: max diff {d:.3e} m > {TOL_M:g} m, or gaps differ ({same_gaps})")

for f in failures:
    print("FAIL:", f)
sys.exit(1 if failures else 0)
