"""Each of the four MediaPipe Hands models on the C++ CPU path (tools/detector_graph_run)
against the independent runner (@tensorflow/tfjs-tflite: TFLite + XNNPACK in WASM), on the
goldens of tests/py/detector_goldens.py: the real photos and video frames of tests/data/hands
letterboxed for palm detection, 224x224 rotated crops around the hands palm detection finds
for the landmark models, and synthetic patterns.

Metric, per model and output tensor, over all its inputs: max |ours − runner| / max |runner|.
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
import detector_goldens  # noqa: E402

SOURCE = HERE.parents[1]
REL_TOL = 1e-4


def tool():
    build = Path(os.environ.get("HAPTIC_BUILD", SOURCE / "build"))
    exe = build / "tools" / "detector_graph_run"
    if not exe.is_file():
        raise SystemExit(f"{exe} not built (cmake --build {build} --target detector_graph_run)")
    return exe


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
    exe = tool()
    failures = []
    for name in detector_goldens.MODELS:
        g = detector_goldens.goldens(name)
        want = {k: g[k] for k in g if k.startswith("Identity")}
        x = np.ascontiguousarray(g["input"], dtype=np.float32)
        model = detector_goldens.model_path(name)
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
                  f"{rel:.3g}  (max|runner| {np.max(np.abs(w)):.4g}, {len(x)} inputs)", flush=True)
            if not rel <= REL_TOL:
                failures.append(f"{name} {key}: {rel:.3g} > {REL_TOL}")
    if failures:
        print("FAIL:\n  " + "\n  ".join(failures))
        return 1
    print("OK")
    return 0


if __name__ == "__main__":
    sys.exit(main())
