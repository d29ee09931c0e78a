"""`haptic run`, `refine` and `batch` from a video alone (issue 14.5): without --boxes the hand
tracker runs first, its boxes and keypoints are kept in OUT/inputs/, the network runs on those
boxes (the same numbers as a run given them with --boxes), `refine --run OUT` finds the
keypoints by itself, a batch manifest line may leave the boxes out, and a video without hands
is one clear error with no output folder; the Vulkan backend too. Real footage: the first frames of MediaPipe's ASL
video (tests/data/hands); the network is the demo's small random-weight model.
"""
import json
import os
import subprocess
import sys
import tempfile

import cv2
import numpy as np

from hand_data import DATA, frames_folder, missing_models_status
from checks import check, failures

FRAMES = 10


def run(args, timeout=900):
    return subprocess.run(args, capture_output=True, text=True, timeout=timeout)


def main():
    haptic = os.environ.get("HAPTIC_BIN")
    if not haptic or not os.path.exists(haptic):
        print("SKIP: HAPTIC_BIN not set")
        return 77
    status = missing_models_status()
    if status is not None:
        return status
    with tempfile.TemporaryDirectory() as tmp:
        r = run([haptic, "demo", "--out", os.path.join(tmp, "demo"), "--frames", "2", "--no-videos",
                 "--backend", "cpu", "--quiet"])
        check(r.returncode == 0, f"demo makes the small weights ({r.stderr.strip()[-300:]})")
        weights = os.path.join(tmp, "demo", "inputs", "demo_weights.safetensors")
        clip = os.path.join(tmp, "asl")
        frames_folder(os.path.join(DATA, "asl_hand.mp4"), FRAMES, clip)
        common = ["--weights", weights, "--backend", "cpu", "--no-videos", "--quiet"]

        out = os.path.join(tmp, "run")
        r = run([haptic, "run", "--video", clip, "--out", out] + common)
        check(r.returncode == 0, f"run without --boxes exits 0 ({r.stderr.strip()[-400:]})")
        inputs = os.path.join(out, "inputs")
        for f in ("boxes.json", "keypoints.json"):
            check(os.path.exists(os.path.join(inputs, f)), f"OUT/inputs/{f} is kept")
        check(os.path.exists(os.path.join(out, "right.npz")), "the detected right hand is a track")
        summary = json.load(open(os.path.join(out, "summary.json"))) if r.returncode == 0 else {}
        det = summary.get("detection", {})
        check(det.get("frames") == FRAMES and det.get("tracks", [{}])[0].get("id") == "right",
              f"summary.json records the detection ({det})")
        check(summary.get("boxes") == os.path.join(os.path.abspath(out), "inputs", "boxes.json"),
              f"summary.json names the kept boxes where they are ({summary.get('boxes')})")

        # The same on Vulkan (lavapipe here: the tracker's graphs ~30x slower, so 3 frames).
        short = os.path.join(tmp, "asl3")
        frames_folder(os.path.join(DATA, "asl_hand.mp4"), 3, short)
        vk = os.path.join(tmp, "run_vk")
        r = run([haptic, "run", "--video", short, "--out", vk, "--weights", weights, "--backend", "vulkan",
                 "--window", "2", "--no-videos", "--quiet"])
        check(r.returncode == 0 and os.path.exists(os.path.join(vk, "inputs", "keypoints.json")) and
              os.path.exists(os.path.join(vk, "right.npz")),
              f"run without --boxes on Vulkan detects and runs ({r.stderr.strip()[-300:]})")

        # The same boxes given explicitly give the same numbers.
        out2 = os.path.join(tmp, "run_given")
        r = run([haptic, "run", "--video", clip, "--boxes", os.path.join(inputs, "boxes.json"), "--out", out2] + common)
        check(r.returncode == 0, f"run with the detected boxes given exits 0 ({r.stderr.strip()[-300:]})")
        if r.returncode == 0 and os.path.exists(os.path.join(out, "right.npz")):
            a, b = np.load(os.path.join(out, "right.npz")), np.load(os.path.join(out2, "right.npz"))
            check(all(np.array_equal(a[k], b[k]) for k in a.files), "detected and given boxes: identical tracks")

        # refine finds the detected keypoints itself.
        ref = os.path.join(tmp, "refined")
        r = run([haptic, "refine", "--run", out, "--out", ref, "--iterations", "3"])
        check(r.returncode == 0, f"refine --run OUT without --keypoints exits 0 ({r.stderr.strip()[-400:]})")
        check(os.path.exists(os.path.join(ref, "right.npz")), "refine wrote the refined track")
        given = os.path.join(tmp, "run_given")
        r = run([haptic, "refine", "--run", given, "--out", os.path.join(tmp, "never"), "--iterations", "3"])
        check(r.returncode != 0 and "--keypoints" in r.stderr and "inputs/keypoints.json" in r.stderr,
              f"refine of a run made with boxes asks for --keypoints ({r.stderr.strip()[-200:]})")

        # A batch whose manifest leaves the boxes out (a lone path, and "-").
        manifest = os.path.join(tmp, "manifest.txt")
        with open(manifest, "w") as f:
            f.write(f"{clip}\n{clip} - again\n")
        bout = os.path.join(tmp, "batch")
        r = run([haptic, "batch", "--manifest", manifest, "--out", bout, "--weights", weights, "--backend", "cpu",
                 "--no-videos", "--quiet"])
        check(r.returncode == 0, f"batch without boxes exits 0 ({r.stderr.strip()[-400:]})")
        for name in ("asl", "again"):
            check(os.path.exists(os.path.join(bout, name, "inputs", "keypoints.json")) and
                  os.path.exists(os.path.join(bout, name, "right.npz")), f"batch video {name}: detected and run")
        if os.path.exists(os.path.join(bout, "asl", "right.npz")):
            a, b = np.load(os.path.join(out, "right.npz")), np.load(os.path.join(bout, "asl", "right.npz"))
            check(all(np.array_equal(a[k], b[k]) for k in a.files),
                  "batch and run give the same track")

        # No hand in the video: one error naming it, no output folder.
        dark = os.path.join(tmp, "dark")
        os.makedirs(dark)
        for i in range(3):
            cv2.imwrite(os.path.join(dark, f"{i}.png"), np.full((240, 320, 3), 30, np.uint8))
        o = os.path.join(tmp, "dark_out")
        r = run([haptic, "run", "--video", dark, "--out", o] + common)
        check(r.returncode != 0 and "found no hand" in r.stderr and dark in r.stderr,
              f"a video without hands is refused, naming it ({r.stderr.strip()[-200:]})")
        check(not os.path.exists(o), "and leaves no output folder")
    if failures:
        print(f"{len(failures)} check(s) failed")
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
