"""The independent TFLite runner (tests/py/tflite_runner.py + tests/tflite_runner/run_tflite.js):
a batch gives the same bits as one call per input (the model is loaded once and reused), the
outputs have the models' shapes, bad inputs are refused with a clear error, and the missing-
runner policy holds (skip locally, fail with CI=true). Whether its numbers are right is checked
against MediaPipe's own expected keypoints in test_detector_goldens.py.
"""
import os
import subprocess
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
import detector_goldens as dg  # noqa: E402
import tflite_runner  # noqa: E402

failures = []


def check(cond, what):
    print(("ok   " if cond else "FAIL ") + what, flush=True)
    if not cond:
        failures.append(what)


def policy_case(ci):
    """Runs the runner with HAPTIC_TFLITE_RUNNER pointing nowhere; returns (exit code, output)."""
    env = dict(os.environ, HAPTIC_TFLITE_RUNNER="/nonexistent/haptic-tflite-runner")
    env.pop("CI", None)
    if ci:
        env["CI"] = "true"
    code = ("import sys, numpy as np; sys.path.insert(0, %r); import tflite_runner; "
            "tflite_runner.run('x.tflite', np.zeros((1, 4, 4, 3), np.float32))" % str(HERE))
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env,
                       timeout=60)
    return p.returncode, p.stdout + p.stderr


def main():
    rc, out = policy_case(ci=False)
    check(rc == 77 and "SKIP:" in out and "setup_tflite_runner.sh" in out,
          f"runner missing, locally: skip (exit 77) naming the setup script (got {rc}: {out[-200:]!r})")
    rc, out = policy_case(ci=True)
    check(rc not in (0, 77) and "RunnerMissing" in out and "CI=true" in out,
          f"runner missing, CI=true: a failure (got {rc})")

    tflite_runner.require()
    palm = dg.model_path("palm_detection_lite")
    rng = np.random.default_rng(3)
    x = rng.random((3, 192, 192, 3), dtype=np.float32)
    batch, info = tflite_runner.run_timed(palm, x)
    check(sorted(batch) == ["Identity", "Identity_1"], f"palm outputs {sorted(batch)}")
    check(batch["Identity"].shape == (3, 2016, 18) and batch["Identity_1"].shape == (3, 2016, 1),
          f"palm output shapes {[v.shape for v in batch.values()]}")
    check(len(info["ms"]) == 3 and all(t > 0 for t in info["ms"]), f"per-run ms {info['ms']}")
    check(np.isfinite(batch["Identity"]).all() and np.abs(batch["Identity"]).max() > 0,
          "palm regressors finite and not all zero")
    # One node process per input must give the very same bits: the runtime is deterministic on
    # one thread, so any difference would mean inputs or outputs got mixed up within a batch.
    for i in range(3):
        one = tflite_runner.run(palm, x[i])
        same = all(np.array_equal(one[k][0], batch[k][i]) for k in batch)
        check(same, f"batch row {i} equals a run of that input alone")
    check(not np.array_equal(batch["Identity"][0], batch["Identity"][1]),
          "different inputs give different outputs")

    lm = tflite_runner.run(dg.model_path("hand_landmark_lite"),
                           rng.random((2, 224, 224, 3), dtype=np.float32))
    check({k: v.shape for k, v in lm.items()} ==
          {"Identity": (2, 63), "Identity_1": (2, 1), "Identity_2": (2, 1), "Identity_3": (2, 63)},
          f"landmark output shapes {({k: v.shape for k, v in lm.items()})}")
    check(((lm["Identity_1"] >= 0) & (lm["Identity_1"] <= 1)).all(),
          "presence is a probability (LOGISTIC inside the model)")

    for bad, what in ((np.zeros((1, 224, 224, 3), np.float32), "224x224 into the 192x192 palm model"),
                      (np.zeros((1, 192, 192, 3), np.float64), "float64 inputs")):
        try:
            tflite_runner.run(palm, bad)
            check(False, f"{what} refused")
        except (ValueError, RuntimeError) as e:
            check("192" in str(e) or "float" in str(e), f"{what} refused: {str(e)[:120]}")

    print(f"{len(failures)} failed" if failures else "all passed")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
