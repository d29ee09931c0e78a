"""Each of the four MediaPipe Hands models on the C++ CPU path (tools/detector_graph_run)
against the independent runner (@tensorflow/tfjs-tflite: TFLite + XNNPACK in WASM,
tests/py/tflite_runner.py), on real photos (tests/data/hands, Apache-2.0, when present) and
on deterministic synthetic images.

Metric, per model and output tensor, over the whole batch: max |ours − runner| / max |runner|.
Bound 1e-4 (fp32). Why that is the right size: both sides compute in float32 with different
summation orders and kernels (XNNPACK's GEMM, our register-blocked one); each conv adds a
relative error of about K·eps ≈ 1e-4 at worst (K ≤ 1152, eps 1.2e-7) but typically √K·eps,
and normalising by the output's range keeps near-zero entries from dominating.

Run: HAPTIC_BUILD=build python3 tests/py/test_detector_models.py [--backend cpu]
Prints one line per model and output with the measured value.
"""
import argparse
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
import tflite_runner  # noqa: E402

SOURCE = HERE.parents[1]
MODELS = {  # name: input size
    "palm_detection_full": 192,
    "palm_detection_lite": 192,
    "hand_landmark_full": 224,
    "hand_landmark_lite": 224,
}
REL_TOL = 1e-4


def model_dir():
    for d in [os.environ.get("HAPTIC_MODELS"), Path.home() / ".cache" / "haptic-vk" / "models",
              "/work/models"]:
        if d and all((Path(d) / (m + ".tflite")).is_file() for m in MODELS):
            return Path(d)
    return None


def tool():
    build = Path(os.environ.get("HAPTIC_BUILD", SOURCE / "build"))
    exe = build / "tools" / "detector_graph_run"
    if not exe.is_file():
        raise SystemExit(f"{exe} not built (cmake --build {build} --target detector_graph_run)")
    return exe


def photos(size):
    """The test photos, each centre-cropped to a square and resized to size×size, RGB in [0,1]."""
    d = SOURCE / "tests" / "data" / "hands"
    out = []
    if d.is_dir():
        import cv2
        for p in sorted(d.glob("*.jpg")):
            img = cv2.imread(str(p), cv2.IMREAD_COLOR)
            if img is None:
                continue
            h, w = img.shape[:2]
            s = min(h, w)
            img = img[(h - s) // 2:(h - s) // 2 + s, (w - s) // 2:(w - s) // 2 + s]
            img = cv2.resize(img, (size, size), interpolation=cv2.INTER_AREA)
            out.append(img[:, :, ::-1].astype(np.float32) / 255.0)
    return out


def synthetic(size, n, seed):
    """Smooth colour fields plus noise: structured like images, values in [0, 1]."""
    rng = np.random.default_rng(seed)
    yy, xx = np.mgrid[0:size, 0:size].astype(np.float32) / size
    ims = []
    for _ in range(n):
        f = rng.uniform(1, 6, size=(3, 2))
        ph = rng.uniform(0, 6.3, size=(3,))
        im = np.stack([0.5 + 0.4 * np.sin(f[c, 0] * 6.28 * xx + f[c, 1] * 6.28 * yy + ph[c])
                       for c in range(3)], axis=-1)
        im += rng.normal(0, 0.05, size=im.shape)
        ims.append(np.clip(im, 0, 1).astype(np.float32))
    return ims


def run_ours(exe, model, x, backend, tmp):
    inp, outp = Path(tmp) / "in.npy", Path(tmp) / "out.npz"
    np.save(inp, x)
    p = subprocess.run([str(exe), str(model), str(inp), str(outp), "--backend", backend],
                       capture_output=True, text=True, timeout=600)
    if p.returncode != 0:
        raise RuntimeError(f"detector_graph_run failed on {model}:\n{p.stderr}")
    with np.load(outp) as z:
        return {k: z[k] for k in z.files}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--backend", default="cpu")
    a = ap.parse_args()
    d = model_dir()
    if d is None:
        tflite_runner.missing("the MediaPipe Hands models are not installed (tools/fetch_models.sh)")
    tflite_runner.require()
    exe = tool()
    failures = []
    for name, size in MODELS.items():
        ims = photos(size) + synthetic(size, 2, seed=len(name))
        x = np.stack(ims).astype(np.float32)
        model = d / (name + ".tflite")
        want = tflite_runner.run(model, x)
        with tempfile.TemporaryDirectory(prefix="haptic_det_") as tmp:
            got = run_ours(exe, model, x, a.backend, tmp)
        for key in sorted(want):
            if key not in got:
                failures.append(f"{name}: output {key} missing from ours")
                continue
            g, w = got[key], want[key]
            if g.shape != w.shape:
                failures.append(f"{name} {key}: shape {g.shape}, runner {w.shape}")
                continue
            rel = float(np.max(np.abs(g.astype(np.float64) - w)) / max(np.max(np.abs(w)), 1e-30))
            print(f"{name:22s} {key:11s} {str(w.shape):16s} max|ours-runner|/max|runner| = "
                  f"{rel:.3g}  (max|runner| {np.max(np.abs(w)):.4g}, {len(ims)} images)", flush=True)
            if not rel <= REL_TOL:
                failures.append(f"{name} {key}: {rel:.3g} > {REL_TOL}")
    if failures:
        print("FAIL:\n  " + "\n  ".join(failures))
        return 1
    print("OK")
    return 0


if __name__ == "__main__":
    sys.exit(main())
