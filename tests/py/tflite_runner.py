"""The independent TFLite runner for the detector tests, from Python.

Runs an unmodified .tflite file with @tensorflow/tfjs-tflite (Google's TFLite runtime + XNNPACK
in WASM, one thread) through tests/tflite_runner/run_tflite.js in ONE node process per call:
the model is loaded once and run on every input of the batch.

    import tflite_runner
    out = tflite_runner.run("palm_detection_full.tflite", x)   # x: float32 [N,192,192,3]
    out["Identity"].shape == (N, 2016, 18); out["Identity_1"].shape == (N, 2016, 1)
    out, info = tflite_runner.run_timed(path, x)               # info["ms"]: per-run ms

Where it looks (tools/setup_tflite_runner.sh installs there): $HAPTIC_TFLITE_RUNNER, else
${XDG_CACHE_HOME:-~/.cache}/haptic-vk/tflite-runner; node is $HAPTIC_NODE or `node` on PATH.

When the runner is missing: with CI=true (or 1/yes) it is a FAILURE (RunnerMissing is raised:
CI's tools/setup.sh installs it, so its absence is a broken setup, not a reason to pass);
otherwise the test SKIPS: "SKIP: ..." is printed and the process exits 77 (ctest's skip code).
Callers that want to decide for themselves use available() or run(..., on_missing="raise").

Run as a program it times each detector model: python3 tests/py/tflite_runner.py [--reps N]
"""
import json
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

SOURCE = Path(__file__).resolve().parents[2]
RUN_JS = SOURCE / "tests" / "tflite_runner" / "run_tflite.js"
WASM = Path("node_modules/@tensorflow/tfjs-tflite/wasm/tflite_web_api_cc_simd.wasm")


class RunnerMissing(RuntimeError):
    """The runner (node or the npm packages) is not installed."""


def in_ci():
    return os.environ.get("CI", "").lower() in ("1", "true", "yes")


def missing(message):
    """The project's policy for a missing test prerequisite: fail in CI, skip (exit 77) locally."""
    if in_ci():
        raise RunnerMissing(message + " (CI=true: a missing prerequisite fails the test)")
    print("SKIP: " + message, flush=True)
    sys.exit(77)


def _cache_home():
    if os.environ.get("XDG_CACHE_HOME"):
        return Path(os.environ["XDG_CACHE_HOME"])
    return Path.home() / ".cache"


def runner_dir():
    env = os.environ.get("HAPTIC_TFLITE_RUNNER")
    return Path(env) if env else _cache_home() / "haptic-vk" / "tflite-runner"


def node_binary():
    return os.environ.get("HAPTIC_NODE") or shutil.which("node")


def available():
    """(True, "") when the runner can run, else (False, why and how to fix it)."""
    node = node_binary()
    if not node:
        return False, "node not found (apt-get install nodejs npm, or tools/setup.sh)"
    d = runner_dir()
    if not (d / WASM).is_file():
        return False, (f"the tfjs-tflite runner is not installed in {d} "
                       f"(run tools/setup_tflite_runner.sh)")
    return True, ""


def require():
    ok, why = available()
    if not ok:
        missing(why)


def run_timed(model_path, inputs, on_missing="policy", timeout=900):
    """Runs the model on each of inputs[0..N) (float32 NHWC, [N,H,W,C] or one [H,W,C]).

    Returns (outputs, info): outputs maps each output name to a float32 array [N, ...] (the
    model's batch-1 output shape with the 1 replaced by N); info is the runner's report
    {"inputs": [[name, shape]], "outputs": [[name, shape]], "load_ms": float, "ms": [N floats],
    "cpu_ms": [N floats]} (wall and CPU time of each run; the first run includes XNNPACK's
    one-time setup, several hundred ms).
    on_missing: "policy" (CI fail / local skip, see the module doc) or "raise" (RunnerMissing).
    Raises ValueError for inputs that do not fit the model, RuntimeError when the runner fails.
    """
    ok, why = available()
    if not ok:
        if on_missing == "raise":
            raise RunnerMissing(why)
        missing(why)
    model_path = Path(model_path)
    if not model_path.is_file():
        raise FileNotFoundError(f"{model_path}: no such model file")
    x = np.asarray(inputs)
    if x.dtype != np.float32:
        raise ValueError(f"inputs are {x.dtype}, expected float32")
    if x.ndim == 3:
        x = x[None]
    if x.ndim != 4 or x.shape[0] < 1:
        raise ValueError(f"inputs have shape {x.shape}, expected [N,H,W,C] with N >= 1")
    n = x.shape[0]
    env = dict(os.environ)
    env["NODE_PATH"] = str(runner_dir() / "node_modules")
    with tempfile.TemporaryDirectory(prefix="haptic_tflite_") as tmp:
        in_file = Path(tmp) / "inputs.f32"
        np.ascontiguousarray(x, dtype="<f4").tofile(in_file)
        out_dir = Path(tmp) / "out"
        p = subprocess.run([node_binary(), str(RUN_JS), str(model_path), str(in_file), str(n),
                            str(out_dir)], capture_output=True, text=True, env=env,
                           timeout=timeout)
        if p.returncode != 0:
            raise RuntimeError(f"tflite runner failed on {model_path} (exit {p.returncode}):\n"
                               + p.stderr.strip())
        lines = [ln for ln in p.stdout.splitlines() if ln.startswith("{")]
        if not lines:
            raise RuntimeError(f"tflite runner printed no report for {model_path}:\n{p.stdout}")
        info = json.loads(lines[-1])
        in_shape = tuple(info["inputs"][0][1])
        if in_shape[0] != 1 or tuple(x.shape[1:]) != in_shape[1:]:
            raise ValueError(f"{model_path.name}: inputs have shape {x.shape}, the model takes "
                             f"{list(in_shape)} (N x {list(in_shape[1:])})")
        outputs = {}
        for name, shape in info["outputs"]:
            if shape[0] != 1:
                raise RuntimeError(f"{model_path.name}: output {name} has batch {shape[0]}, not 1")
            a = np.fromfile(out_dir / (name + ".f32"), dtype="<f4")
            outputs[name] = a.reshape([n] + list(shape[1:])).astype(np.float32)
    return outputs, info


def run(model_path, inputs, on_missing="policy", timeout=900):
    """run_timed without the report: {output name: float32 array [N, ...]}."""
    return run_timed(model_path, inputs, on_missing=on_missing, timeout=timeout)[0]


def _time_models(argv):
    import argparse
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    import detector_goldens
    ap = argparse.ArgumentParser(description="time the independent runner on the 4 models")
    ap.add_argument("--reps", type=int, default=10, help="timed runs per model (after 2 warm-up)")
    ap.add_argument("--models", default="", help="model folder (default: as detector_goldens)")
    a = ap.parse_args(argv)
    rng = np.random.default_rng(0)
    for name in detector_goldens.MODELS:
        path = detector_goldens.model_path(name, a.models)
        size = detector_goldens.INPUT_SIZE[name]
        x = rng.random((a.reps + 2, size, size, 3), dtype=np.float32)
        _, info = run_timed(path, x)
        ms, cpu = np.array(info["ms"][2:]), np.array(info["cpu_ms"][2:])
        print(f"{name:22s} wall median {np.median(ms):6.1f} ms  min {ms.min():6.1f} ms | "
              f"CPU median {np.median(cpu):6.1f} ms  min {cpu.min():6.1f} ms  "
              f"({len(ms)} runs, 1 thread, load {info['load_ms']:.0f} ms)")


if __name__ == "__main__":
    _time_models(sys.argv[1:])
