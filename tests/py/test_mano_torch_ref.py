"""`haptic mano` (both backends) against a PyTorch MANO written from SPEC §2, on the synthetic hand
at random poses and betas, batch sizes 1, 7 and 64."""
import os
import sys
import tempfile

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import mano_common as mc  # noqa: E402


def main():
    hb, tool = mc.programs()
    try:
        import torch  # noqa: F401
    except ImportError:
        mc.skip("torch not available in " + sys.executable)
    failures = 0
    with tempfile.TemporaryDirectory() as d:
        model_path, m = mc.synthetic_model(tool, d, seed=4)
        for seed, n in ((1, 1), (2, 7), (3, 64)):
            rng = np.random.default_rng(seed)
            inp = mc.random_inputs(rng, n)
            R = np.concatenate([inp["global_orient"], inp["hand_pose"]], 1)
            verts, joints = mc.mano_forward_torch(m, R, inp["betas"])
            for backend in ("cpu", "vulkan"):
              got = mc.run_mano(hb, model_path, inp, d, "b%d" % n, backend)
              for key, ref in (("vertices", verts), ("joints", joints)):
                err = np.abs(got[key].astype(np.float64) - ref).max()
                # The CPU path accumulates in double and rounds once (~6e-8 relative); the
                # float32 GPU kernel sums 135 correctives and 16 skinning terms: 1e-5 of the
                # largest coordinate covers both with margin, far below any wrong index.
                tol = 1e-5 * np.abs(ref).max()
                ok = got[key].shape == ref.shape and err <= tol
                print("%-6s batch %2d seed %d %-8s max err %.3e tol %.3e %s"
                      % (backend, n, seed, key, err, tol, "ok" if ok else "FAIL"))
                failures += not ok
    sys.exit(1 if failures else 0)


if __name__ == "__main__":
    main()
