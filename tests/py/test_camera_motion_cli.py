"""End to end (issue 18): `haptic run --camera-motion estimate` on the moving-camera demo (`haptic
demo --moving-camera`, whose true poses are known) writes world outputs on both backends: the
estimated rotations agree with the truth within the issue's goal (mean <= 0.5 deg, max <= 1.5 deg),
the translation is zero and summary.json says it is unknown, the per-frame inlier counts are
recorded, and the world arrays are the camera ones turned by the estimated rotation. Both camera
options at once are refused.
"""
import json
import os
import subprocess
import sys
import tempfile

import numpy as np
from checks import check, exit_status

FRAMES = 16


def run(args):
    return subprocess.run(args, capture_output=True, text=True, timeout=900)


def angle_deg(Ra, Rb):
    c = (np.trace(Ra @ Rb.T) - 1) / 2
    return float(np.degrees(np.arccos(np.clip(c, -1, 1))))


def check_estimated_run(out, backend, truth):
    summary = json.load(open(os.path.join(out, "summary.json")))
    cam = summary.get("camera", {})
    check(cam.get("source") == "estimated" and cam.get("translation_known") is False,
          f"{backend}: summary.json camera estimated, translation unknown ({cam.get('source')})")
    support = cam.get("support", [])
    check(len(support) == FRAMES and support[0] == -1 and min(support[1:]) >= 8,
          f"{backend}: an inlier count per frame after the first ({support[:4]}...)")
    for tid in ("right", "left"):
        z = np.load(os.path.join(out, tid + ".npz"))
        est = z["cam_T_world"].astype(np.float64)
        err = [angle_deg(est[f, :3, :3], truth[f, :3, :3]) for f in range(FRAMES)]
        # The goal; the demo's 2.5 cm shift in front of the 8 m wall reads as ~0.2 deg.
        check(np.mean(err) <= 0.5 and np.max(err) <= 1.5,
              f"{backend}: {tid} rotation error mean {np.mean(err):.3f} max {np.max(err):.3f} deg")
        check(np.all(est[:, :3, 3] == 0), f"{backend}: {tid} estimated translation is zero")
        R = est[:, :3, :3]
        want = np.einsum("fji,fnj->fni", R, z["joints"].astype(np.float64))
        # float32 outputs rounded once from double: half an ulp of the largest coordinate.
        bound = np.abs(want).max() * 2.0 ** -23
        valid = z["valid"]
        d = np.abs(z["world_joints"][valid] - want[valid]).max()
        check(d <= bound, f"{backend}: {tid} world_joints = R^T joints (|d| {d:.2e} <= {bound:.2e})")


def main():
    haptic = os.environ.get("HAPTIC_BIN")
    if not haptic or not os.path.exists(haptic):
        print("SKIP: HAPTIC_BIN (the haptic program) is not set or missing")
        return 77
    with tempfile.TemporaryDirectory() as tmp:
        demo = os.path.join(tmp, "demo")
        r = run([haptic, "demo", "--moving-camera", "--out", demo, "--frames", str(FRAMES), "--backend", "cpu",
                 "--quiet", "--no-videos"])
        check(r.returncode == 0, f"demo --moving-camera exits 0 ({r.stderr.strip()[-300:]})")
        if r.returncode != 0:
            return 1
        inputs = os.path.join(demo, "inputs")
        truth = np.array(json.load(open(os.path.join(inputs, "camera_poses.json"))), dtype=np.float64)
        common = ["--video", os.path.join(inputs, "demo_input.mp4"), "--boxes", os.path.join(inputs, "demo_boxes.json"),
                  "--weights", os.path.join(inputs, "demo_weights.safetensors"), "--no-videos", "--quiet"]
        for backend in ("vulkan", "cpu"):
            out = os.path.join(tmp, "run_" + backend)
            r = run([haptic, "run"] + common + ["--camera-motion", "estimate", "--backend", backend, "--out", out])
            check(r.returncode == 0, f"{backend}: run --camera-motion estimate exits 0 ({r.stderr.strip()[-300:]})")
            if r.returncode == 0:
                check_estimated_run(out, backend, truth)
        out = os.path.join(tmp, "both")
        r = run([haptic, "run"] + common + ["--camera-motion", "estimate", "--camera-poses",
                                            os.path.join(inputs, "camera_poses.json"), "--out", out])
        check(r.returncode != 0 and "excludes" in r.stderr and not os.path.exists(out),
              f"both camera options refused, nothing written ({r.stderr.strip()[-200:]})")
    return exit_status()


if __name__ == "__main__":
    sys.exit(main())
