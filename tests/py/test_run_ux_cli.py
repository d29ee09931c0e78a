"""The defects a new user met (issue 24), each checked where the user meets it:
- a bad --weights (a .ckpt, a file cut short) is refused before the hand tracker runs, a .ckpt
  with the `haptic convert` command (run, batch, the Python module's Model);
- a video where the tracker finds hands in fewer than half the frames fails in the tracker's
  words, keeps the detection in OUT/inputs/ and --min-track-frames lowers the rule (run, batch,
  Model.run's min_track_frames); the kept boxes can be passed back with --boxes into the same OUT;
- detect.mp4 at --video-size (default 1280), with its writing in the progress and the timing;
- summary.json and run's last line give the detect, load, network and writing times and the true
  end-to-end rate;
- `detect --out` follows run's folder rules (a finished run's folder is refused without --force);
- --box-scale's help and the demo's hint describe the built-in tracker.
Real footage: the first frames of MediaPipe's ASL video (tests/data/hands, 620x1080), the demo's
small random-weight network, the CPU path.
"""
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time

import cv2
import numpy as np

from hand_data import DATA, frames_folder, missing_models_status
from checks import check, exit_status

HANDS = 10  # frames with a hand, then DARK frames without
DARK = 14


def run(args, timeout=900):
    t0 = time.monotonic()
    r = subprocess.run([str(a) for a in args], capture_output=True, text=True, timeout=timeout)
    r.seconds = time.monotonic() - t0
    return r


def error_line(r):
    lines = [l for l in r.stderr.splitlines() if l.startswith("haptic: error: ")]
    return lines[0] if len(lines) == 1 else f"(exit {r.returncode}, {len(lines)} error lines: {r.stderr[-400:]})"


def main():
    haptic = os.environ.get("HAPTIC_BIN")
    if not haptic or not os.path.exists(haptic):
        print("SKIP: HAPTIC_BIN not set")
        return 77
    status = missing_models_status()
    if status is not None:
        return status
    fixtures = os.environ.get("HAPTIC_FIXTURES", "")
    ckpt = os.path.join(fixtures, "tiny.ckpt")
    with tempfile.TemporaryDirectory() as tmp:
        j = lambda *p: os.path.join(tmp, *p)
        r = run([haptic, "demo", "--out", j("demo"), "--frames", "2", "--no-videos", "--backend", "cpu"])
        check(r.returncode == 0, f"demo makes the small weights ({r.stderr.strip()[-300:]})")
        hint = r.stdout + r.stderr
        check("--boxes B" not in hint and "hand tracker finds the hands" in hint,
              f"the demo's hint runs the tracker, not --boxes ({hint.strip()[:300]})")
        weights = j("demo", "inputs", "demo_weights.safetensors")
        clip = j("asl")
        frames_folder(os.path.join(DATA, "asl_hand.mp4"), HANDS, clip)
        common = ["--weights", weights, "--backend", "cpu", "--no-videos"]

        # No hand in this video: the tracker's own failure, which a bad weight file must precede.
        dark = j("dark")
        os.makedirs(dark)
        for i in range(3):
            cv2.imwrite(os.path.join(dark, f"{i}.png"), np.full((240, 320, 3), 30, np.uint8))

        # ---- 1. a bad --weights, refused before the tracker ----
        check(os.path.exists(ckpt), f"the fixture checkpoint {ckpt} exists")
        r = run([haptic, "run", "--video", dark, "--weights", ckpt, "--out", j("o_ckpt"), "--backend", "cpu"])
        e = error_line(r)
        check(r.returncode == 1 and ckpt in e and f"haptic convert --checkpoint {ckpt}" in e,
              f"run: a .ckpt is refused with the convert command ({e})")
        check("found no hand" not in r.stderr and "detect [" not in r.stderr,
              f"run: ... before the hand tracker runs ({r.stderr.strip()[-300:]})")
        check(r.seconds < 5 and not os.path.exists(j("o_ckpt")), f"run: in {r.seconds:.2f} s, no output folder")
        cut = j("cut.safetensors")
        with open(weights, "rb") as f:
            data = f.read()
        with open(cut, "wb") as f:
            f.write(data[: len(data) * 2 // 3])
        r = run([haptic, "run", "--video", dark, "--weights", cut, "--out", j("o_cut"), "--backend", "cpu"])
        e = error_line(r)
        check(r.returncode == 1 and cut in e and "truncated" in e and "found no hand" not in r.stderr,
              f"run: a weight file cut short is refused before the tracker ({e})")
        manifest = j("dark.txt")
        with open(manifest, "w") as f:
            f.write(f"{dark}\n")
        r = run([haptic, "batch", "--manifest", manifest, "--weights", ckpt, "--out", j("b_ckpt"), "--backend", "cpu"])
        e = error_line(r)
        check(r.returncode == 1 and "haptic convert --checkpoint" in e and not os.path.exists(j("b_ckpt")),
              f"batch: a .ckpt is refused with the convert command, before --out is made ({e})")

        # ---- 2. too few hands: the tracker's words, the detection kept, --min-track-frames ----
        mixed = j("mixed")
        shutil.copytree(clip, mixed)
        h, w = cv2.imread(os.path.join(clip, "0000.png")).shape[:2]
        for i in range(HANDS, HANDS + DARK):
            cv2.imwrite(os.path.join(mixed, f"{i:04d}.png"), np.full((h, w, 3), 30, np.uint8))
        out = j("few")
        r = run([haptic, "run", "--video", mixed, "--out", out, "--quiet"] + common)
        e = error_line(r)
        check(r.returncode == 1 and "the hand tracker found hands in only" in e and f"of {HANDS + DARK} frames" in e,
              f"too few hands: the tracker's words ({e})")
        check(".partial." not in e and "--min-track-frames" in e, "... naming no staging file, and the option")
        kept = os.path.join(out, "inputs")
        check(all(os.path.exists(os.path.join(kept, f)) for f in ("boxes.json", "keypoints.json"))
              and os.path.abspath(kept) in e, f"... and the detection is kept in OUT/inputs/ ({os.listdir(tmp)})")
        check(not os.path.exists(os.path.join(out, "summary.json")), "... with no run outputs")
        for bad in ("0", "1.5", "x"):
            r = run([haptic, "run", "--video", mixed, "--out", j("o_bad"), "--min-track-frames", bad] + common)
            check(r.returncode == 2 and "--min-track-frames" in r.stderr and "(0, 1]" in r.stderr,
                  f"--min-track-frames {bad} is a usage error ({r.stderr.strip()[-200:]})")
        # The same folder again (it holds only the kept detection), the rule lowered.
        r = run([haptic, "run", "--video", mixed, "--out", out, "--min-track-frames", "0.3"] + common)
        check(r.returncode == 0 and os.path.exists(os.path.join(out, "right.npz")),
              f"--min-track-frames 0.3 runs into the folder of the kept detection ({r.stderr.strip()[-300:]})")
        # ---- 4. honest stage times (this run detected its hands) ----
        s = json.load(open(os.path.join(out, "summary.json"))) if r.returncode == 0 else {}
        sec = s.get("seconds", {})
        check(sec.get("detect", 0) > 0 and "load" in sec and "network" in sec and "write" in sec,
              f"summary.json seconds has detect, load, network and write ({sec})")
        check(sec.get("total", 0) >= sec.get("detect", 0) + sec.get("load", 0) + sec.get("network", 0) - 1e-6
              and sec.get("total", 1e9) <= r.seconds,
              f"seconds.total counts the detection and the load, within the command's {r.seconds:.2f} s ({sec})")
        fps = s.get("frames_per_second", 0)
        check(sec.get("total") and abs(fps - (HANDS + DARK) / sec["total"]) < 1e-6 * max(fps, 1),
              f"frames_per_second is frames over the whole time ({fps})")
        last = r.stderr.strip().splitlines()[-1] if r.stderr.strip() else ""
        check("end to end" in last and "detect " in last and "network" in last and "writing" in last,
              f"run's last line gives every stage ({last})")
        # Too few hands again, into the folder of that finished run: the run stays whole and the
        # detection goes beside it.
        r = run([haptic, "run", "--video", mixed, "--out", out, "--quiet"] + common)
        beside = out + ".detection"
        check(r.returncode == 1 and os.path.exists(os.path.join(out, "summary.json")) and
              os.path.exists(os.path.join(beside, "inputs", "boxes.json")) and beside in error_line(r),
              f"a failed rerun leaves the finished run and keeps its detection beside it ({error_line(r)})")
        shutil.rmtree(beside, ignore_errors=True)
        # The kept boxes passed back into the same folder: carried into the new run, not lost.
        out2 = j("few2")
        r = run([haptic, "run", "--video", mixed, "--out", out2, "--quiet"] + common)
        r = run([haptic, "run", "--video", mixed, "--out", out2, "--boxes", os.path.join(out2, "inputs", "boxes.json"),
                 "--min-track-frames", "0.3", "--quiet"] + common)
        s = json.load(open(os.path.join(out2, "summary.json"))) if r.returncode == 0 else {}
        check(r.returncode == 0 and os.path.exists(s.get("boxes", "")) and
              os.path.exists(os.path.join(out2, "inputs", "keypoints.json")),
              f"--boxes OUT/inputs/boxes.json --out OUT: the boxes and keypoints stay in OUT ({r.stderr.strip()[-300:]})")
        # Batch: the rule lowered for every video.
        manifest = j("mixed.txt")
        with open(manifest, "w") as f:
            f.write(f"{mixed}\n")
        for frac, done in (("0.5", False), ("0.3", True)):
            bout = j(f"batch_{frac}")
            r = run([haptic, "batch", "--manifest", manifest, "--out", bout, "--min-track-frames", frac, "--quiet"]
                    + common)
            ok = os.path.exists(os.path.join(bout, "mixed", "right.npz"))
            report = os.path.join(bout, "summary.json")
            said = r.stdout + r.stderr + (open(report).read() if os.path.exists(report) else "")
            check(ok == done and (done or "hand tracker found hands in only" in said),
                  f"batch --min-track-frames {frac}: {'runs' if done else 'fails in the tracker words'} "
                  f"({r.stderr.strip()[-300:]})")

        # ---- 3. detect.mp4 at --video-size, its writing timed ----
        for size, expect in ((None, (620, 1080)), ("540", (310, 540)), ("0", (620, 1080))):
            d = j(f"det_{size}")
            args = [haptic, "detect", "--video", clip, "--out", d, "--backend", "cpu"]
            r = run(args + (["--video-size", size] if size else []))
            cap = cv2.VideoCapture(os.path.join(d, "detect.mp4"))
            got = (int(cap.get(cv2.CAP_PROP_FRAME_WIDTH)), int(cap.get(cv2.CAP_PROP_FRAME_HEIGHT)))
            check(r.returncode == 0 and got == expect, f"detect --video-size {size}: detect.mp4 is {got}, expected {expect}")
            check("writing" in r.stdout and "writing detect.mp4 [" in r.stderr,
                  f"detect {size}: the writing has progress and its time ({r.stdout.strip()[:300]})")
        r = run([haptic, "detect", "--video", clip, "--out", j("det_bad"), "--video-size", "8"])
        check(r.returncode == 2 and "--video-size" in r.stderr, "detect --video-size 8 is a usage error")

        # ---- 6. detect --out: run's folder rules ----
        r = run([haptic, "detect", "--video", clip, "--out", out, "--backend", "cpu", "--no-videos"])
        e = error_line(r)
        check(r.returncode == 1 and "not empty" in e and "--force" in e and
              os.path.exists(os.path.join(out, "summary.json")) and not os.path.exists(os.path.join(out, "boxes.json")),
              f"detect into a finished run's folder is refused, the run left whole ({e})")
        r = run([haptic, "detect", "--video", clip, "--out", j("det_None"), "--backend", "cpu", "--no-videos"])
        check(r.returncode == 0 and not os.path.exists(os.path.join(j("det_None"), "detect.mp4")),
              f"detect again into its own folder replaces it whole ({r.stderr.strip()[-200:]})")
        check(not any(".partial." in n for n in os.listdir(tmp)), f"no staging folder is left ({os.listdir(tmp)})")
        r = run([haptic, "detect", "--video", clip, "--out", out, "--backend", "cpu", "--no-videos", "--force"])
        check(r.returncode == 0 and os.path.exists(os.path.join(out, "boxes.json")) and
              not os.path.exists(os.path.join(out, "summary.json")), "detect --force replaces the folder")

        # ---- 9. help ----
        r = run([haptic, "run", "--help"])
        check("0.67" not in r.stdout and "--min-track-frames" in r.stdout, "run --help: no 0.67 for detector boxes")

        # ---- the Python module ----
        module = os.environ.get("HAPTIC_PYMODULE", "")
        if module:
            sys.path.insert(0, os.path.dirname(module))
            import haptic_vk
            try:
                haptic_vk.Model(ckpt, backend="cpu")
                msg = "(no error)"
            except ValueError as ex:
                msg = str(ex)
            check("haptic convert --checkpoint" in msg, f"Model(.ckpt): ValueError with the convert command ({msg})")
            model = haptic_vk.Model(weights, backend="cpu")
            try:
                model.run(mixed)
                msg = "(no error)"
            except ValueError as ex:
                msg = str(ex)
            check("the hand tracker found hands in only" in msg and not msg.startswith("boxes"),
                  f"Model.run without boxes: the tracker's words ({msg})")
            tracks = model.run(mixed, min_track_frames=0.3)
            check("right" in tracks, f"Model.run(min_track_frames=0.3) runs ({sorted(tracks)})")
    return exit_status()


if __name__ == "__main__":
    sys.exit(main())
