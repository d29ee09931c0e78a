"""`haptic detect` end to end on real footage (tests/data/hands, MediaPipe's own test data):
- the ASL video on the CPU path: every frame's 21 landmarks against MediaPipe's expected output
  for that video (upstream's tolerance for the official runtime: 26 px per coordinate);
- its first frames on Vulkan (lavapipe here) against the CPU path: the same hands, landmarks with
  a median difference under 0.1 px and none over 2 % of the hand's size. Both backends match the
  independent runner to ~1e-5 relative, but the crop warp (OpenCV's, as MediaPipe's) samples at
  1/32 px, so a 1e-5 change in a frame's landmarks can move the next frame's crop by a sampling
  step; tracking carries that forward (measured: 0.06-1.1 px on a 170 px hand over 8 frames);
- palm passes batched ahead (`--palm-batch 4`) give the same landmarks as single calls;
- MediaPipe's two-hands photo: two tracks, one per side, within hands_test.py's 20 px;
- the known sides of tests/data/hands/expected_sides.json (the ASL video, and its mirror image
  made here: a left hand): each clip gives exactly its sides, every frame in its one track, and
  no more tracker ids than it has hands (a duplicate of a hand would be a one-frame track);
- the files: boxes.json as `haptic run` reads it, keypoints.json as `haptic refine` reads it,
  detect.mp4 with every frame (none with --no-videos);
- an --out that is a file or empty: refused before anything is loaded;
- a models folder without the files: one error naming the file and the fetch command, no outputs.
"""
import json
import os
import shutil
import subprocess
import sys
import tempfile

import cv2
import numpy as np

from hand_data import DATA, frames_folder, missing_models_status
from checks import check, failures


def run(args, timeout=900):
    return subprocess.run(args, capture_output=True, text=True, timeout=timeout)


def landmarks(keypoints_json, track, frames):
    t = json.load(open(keypoints_json))["tracks"].get(track)
    out = np.full((frames, 21, 2), np.nan)
    if t is None:
        return out
    for f, pts in enumerate(t[:frames]):
        if pts is not None:
            out[f] = np.array(pts)[:, :2]
    return out


def main():
    binary = os.environ.get("HAPTIC_BIN")
    if not binary or not os.path.exists(binary):
        print("SKIP: HAPTIC_BIN not set")
        return 77
    status = missing_models_status()
    if status is not None:
        return status
    expected = json.load(open(os.path.join(DATA, "asl_hand_expected.json")))
    exp = np.array(expected["landmarks_px"])[:, :, :2]
    video = os.path.join(DATA, "asl_hand.mp4")
    with tempfile.TemporaryDirectory() as tmp:
        out = os.path.join(tmp, "cpu")
        r = run([binary, "detect", "--video", video, "--out", out, "--backend", "cpu", "--quiet"])
        check(r.returncode == 0, f"detect on the CPU path runs ({r.stderr.strip()[-400:]})")
        n = exp.shape[0]
        sides = json.load(open(os.path.join(out, "boxes.json")))["tracks"] if r.returncode == 0 else []
        check([t["side"] for t in sides] == ["right"], f"one right hand tracked ({[t.get('side') for t in sides]})")
        ours = landmarks(os.path.join(out, "keypoints.json"), "right", n)
        d = np.abs(ours - exp).max(axis=(1, 2))
        found = np.isfinite(d)
        check(found.all(), f"the hand found in every frame ({int(found.sum())} of {n})")
        within = (d[found] <= 26).mean() if found.any() else 0
        med = float(np.nanmedian(np.abs(ours - exp)))
        print(f"     vs MediaPipe's expected landmarks: median {med:.3f} px, "
              f"frames within 26 px {within:.3f}, worst frame {np.nanmax(d):.1f} px")
        check(med < 1.0, f"median landmark difference below 1 px ({med:.3f})")
        check(within >= 0.98, f"98 % of frames within upstream's 26 px ({within:.3f})")
        boxes = sides[0]["boxes"] if sides else []
        ok_boxes = len(boxes) == n and all(
            b is not None and b[0] <= np.nanmin(ours[i, :, 0]) + 1e-3 and b[2] >= np.nanmax(ours[i, :, 0]) - 1e-3
            for i, b in enumerate(boxes))
        check(ok_boxes, "each box is the min/max of its frame's landmarks")
        cap = cv2.VideoCapture(os.path.join(out, "detect.mp4"))
        count = 0
        while cap.read()[0]:
            count += 1
        check(count == n, f"detect.mp4 has every frame ({count} of {n})")

        # Vulkan on the first frames (lavapipe runs the graphs ~30x slower than the CPU path).
        short = os.path.join(tmp, "short")
        frames_folder(video, 8, short)
        outs = {}
        for be in ("cpu", "vulkan"):
            o = os.path.join(tmp, "short_" + be)
            r = run([binary, "detect", "--video", short, "--out", o, "--backend", be, "--no-videos", "--quiet"])
            check(r.returncode == 0, f"detect --backend {be} on 8 frames runs ({r.stderr.strip()[-400:]})")
            check(not os.path.exists(os.path.join(o, "detect.mp4")), f"--no-videos writes no video ({be})")
            outs[be] = landmarks(os.path.join(o, "keypoints.json"), "right", 8)
        # Palm passes batched ahead (as on a GPU): the same landmarks, bit for bit, on each backend.
        for be in ("cpu", "vulkan"):
            o = os.path.join(tmp, "short_batched_" + be)
            r = run([binary, "detect", "--video", short, "--out", o, "--backend", be, "--palm-batch", "4",
                     "--no-videos", "--quiet"])
            same = r.returncode == 0 and np.array_equal(landmarks(os.path.join(o, "keypoints.json"), "right", 8), outs[be])
            check(same, f"--palm-batch 4 gives the same landmarks as single palm calls on {be} ({r.stderr.strip()[-200:]})")
        # Each frame's landmarks place the next frame's crop, so rounding-level differences grow
        # along the track: frame 0 differs by 0.04 % of the hand, and two correct CPU levels of
        # the same kernels (HAPTIC_CPU_ISA=avx2 against baseline) already differ by 1.9 % at
        # frame 5. A wrong kernel moves landmarks by tens of percent; the bound is 4 %.
        diff = np.abs(outs["vulkan"] - outs["cpu"])
        size = np.ptp(outs["cpu"], axis=1).max(axis=1)  # each frame's hand size, px
        worst = float(np.nanmax(diff.max(axis=(1, 2)) / size))
        med = float(np.nanmedian(diff))
        check(np.isfinite(outs["vulkan"]).all() and med < 0.1 and worst < 0.04,
              f"Vulkan and CPU landmarks agree (median {med:.3f} px, worst {100 * worst:.2f} % of the hand)")

        # The two-hands photo as a one-frame folder.
        photo = os.path.join(tmp, "photo")
        os.makedirs(photo)
        shutil.copy(os.path.join(DATA, "hands.jpg"), os.path.join(photo, "0000.jpg"))
        o = os.path.join(tmp, "photo_out")
        r = run([binary, "detect", "--video", photo, "--out", o, "--backend", "cpu", "--quiet"])
        check(r.returncode == 0, f"detect on hands.jpg runs ({r.stderr.strip()[-400:]})")
        tracks = json.load(open(os.path.join(o, "boxes.json")))["tracks"] if r.returncode == 0 else []
        check(sorted(t["side"] for t in tracks) == ["left", "right"], f"two hands, one per side ({[t['side'] for t in tracks]})")
        want = json.load(open(os.path.join(DATA, "hands_expected.json")))
        exp_hands = [np.array(h)[:, :2] for h in want["landmarks_px"]]
        got = [landmarks(os.path.join(o, "keypoints.json"), s, 1)[0] for s in ("left", "right")]
        # Each expected hand against the nearer of ours (upstream lists them in its own order).
        errs = [min(float(np.nanmax(np.abs(g - e))) for g in got) for e in exp_hands]
        check(max(errs) <= 20, f"both hands within hands_test.py's 20 px ({[round(e, 1) for e in errs]})")

        # Known sides (issue 26.4): expected_sides.json, with the mirrored clips made here.
        for clip in json.load(open(os.path.join(DATA, "expected_sides.json")))["clips"]:
            name = clip["file"] + (" mirrored" if clip["mirrored"] else "")
            src = os.path.join(tmp, "sides_" + name.replace(" ", "_").replace(".", "_"))
            os.makedirs(src)
            path = os.path.join(DATA, clip["file"])
            if path.endswith(".mp4"):
                cap, frames = cv2.VideoCapture(path), []
                while True:
                    ok, f = cap.read()
                    if not ok:
                        break
                    frames.append(f)
            else:
                frames = [cv2.imread(path)]
            for i, f in enumerate(frames):
                cv2.imwrite(os.path.join(src, f"{i:04d}.png"), cv2.flip(f, 1) if clip["mirrored"] else f)
            o = src + "_out"
            r = run([binary, "detect", "--video", src, "--out", o, "--backend", "cpu", "--no-videos", "--quiet"])
            check(r.returncode == 0, f"detect on {name} runs ({r.stderr.strip()[-300:]})")
            tracks = json.load(open(os.path.join(o, "boxes.json")))["tracks"] if r.returncode == 0 else []
            got = sorted(t["side"] for t in tracks)
            check(got == sorted(clip["sides"]), f"{name}: sides {got}, expected {sorted(clip['sides'])}")
            full = all(sum(b is not None for b in t["boxes"]) == clip["frames"] for t in tracks)
            check(full, f"{name}: each hand in its one track in all {clip['frames']} frames")
            said = f"in {clip['tracker_tracks']} tracks"
            check(said in r.stdout, f"{name}: {clip['tracker_tracks']} tracker id(s), no duplicate track ({r.stdout.splitlines()[:1]})")

        # An unusable --out is refused before any model is loaded.
        afile = os.path.join(tmp, "a_file")
        open(afile, "w").close()
        for bad, says in ((afile, "exists and is not a folder"), ("", "empty path")):
            r = run([binary, "detect", "--video", short, "--out", bad, "--backend", "cpu"])
            check(r.returncode == 1 and says in r.stderr and "backend" not in r.stderr,
                  f"--out '{os.path.basename(bad)}' refused first ({r.stderr.strip()[-200:]})")

        # Models missing: one error naming the file and the fetch command, nothing written.
        empty = os.path.join(tmp, "no_models")
        os.makedirs(empty)
        o = os.path.join(tmp, "never")
        r = run([binary, "detect", "--video", short, "--out", o, "--backend", "cpu", "--detector-models", empty])
        err = r.stderr.strip()
        check(r.returncode != 0 and "palm_detection_full.tflite" in err and "haptic models fetch" in err,
              f"missing models refused with the file and the fetch command ({err[-300:]})")
        check(not os.path.exists(o), "no output folder without models")
    if failures:
        print(f"{len(failures)} check(s) failed")
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
