"""End to end (issue 6.2): `haptic demo` makes a run folder with known true joints; 2D keypoints
are made from the truth (projected with the run's intrinsics, with pixel noise, a few points
marked unreliable with a low confidence and garbage positions; then one frame without keypoints);
`haptic refine` (Ceres, and AdamW briefly) must write every output file whole, lower its
objective and the keypoint error, not make `haptic eval`'s errors worse, and reject bad
keypoints files with one clear error and no outputs.
"""
import json
import os
import struct
import subprocess
import sys
import tempfile

import numpy as np
from checks import check, failures

FRAMES = 16


def run(args):
    return subprocess.run(args, capture_output=True, text=True, timeout=600)


def project(joints, intr):
    fx, _, cx, cy = intr
    return np.stack([fx * joints[..., 0] / joints[..., 2] + cx, fx * joints[..., 1] / joints[..., 2] + cy], -1)


def glb_ok(path):
    with open(path, "rb") as f:
        data = f.read()
    magic, version, length = struct.unpack("<4sII", data[:12])
    return magic == b"glTF" and version == 2 and length == len(data)


def eval_json(binary, pred, gt, path):
    r = run([binary, "eval", "--pred", pred, "--gt", gt, "--json", path])
    check(r.returncode == 0, f"haptic eval --pred {os.path.basename(pred)} runs ({r.stderr.strip()[-300:]})")
    return json.load(open(path))["overall"] if r.returncode == 0 else {}


def main():
    binary = os.environ.get("HAPTIC_BIN")
    if not binary or not os.path.exists(binary):
        print("SKIP: HAPTIC_BIN not set")
        return 77
    rng = np.random.default_rng(20240612)
    with tempfile.TemporaryDirectory() as tmp:
        demo = os.path.join(tmp, "demo")
        r = run([binary, "demo", "--out", demo, "--no-videos", "--frames", str(FRAMES), "--backend", "cpu"])
        if r.returncode != 0:
            print(r.stdout, r.stderr)
            check(False, "haptic demo runs")
            return 1
        truth_dir = os.path.join(demo, "inputs", "demo_truth")
        summary = json.load(open(os.path.join(demo, "summary.json")))
        ids = [t["id"] for t in summary["tracks"]]
        check(len(ids) == 2, f"the demo has two tracks: {ids}")

        truth_kp, tracks = {}, {}
        for tid in ids:
            pred = np.load(os.path.join(demo, tid + ".npz"))
            gt = np.load(os.path.join(truth_dir, tid + ".npz"))
            uv = project(gt["joints"].astype(np.float64), pred["intrinsics"].astype(np.float64))
            truth_kp[tid] = uv
            noisy = uv + rng.normal(scale=1.5, size=uv.shape)
            conf = np.full(uv.shape[:2] + (1,), 0.9)
            kp = np.concatenate([noisy, conf], -1)
            bad = rng.random(uv.shape[:2]) < 0.05  # unreliable detections: far off, low confidence
            kp[bad, :2] += 250.0
            kp[bad, 2] = 0.1
            tracks[tid] = [[[float(v) for v in p] for p in f] for f in kp]
        kp_path = os.path.join(tmp, "keypoints.json")
        json.dump({"tracks": tracks}, open(kp_path, "w"))

        out = os.path.join(tmp, "refined")
        r = run([binary, "refine", "--run", demo, "--keypoints", kp_path, "--out", out])
        print(r.stdout)
        check(r.returncode == 0, f"haptic refine (ceres) runs ({r.stderr.strip()[-400:]})")
        if r.returncode != 0:
            return 1
        rs = json.load(open(os.path.join(out, "summary.json")))
        for tid in ids:
            a = np.load(os.path.join(demo, tid + ".npz"))
            b = np.load(os.path.join(out, tid + ".npz"))
            check(sorted(a.files) == sorted(b.files), f"{tid}.npz has the run's arrays")
            for k in a.files:
                check(a[k].shape == b[k].shape and a[k].dtype == b[k].dtype, f"{tid}.npz '{k}' shape and dtype")
            check(str(b["side"]) == str(a["side"]), f"{tid}.npz side kept ({b['side']})")
            check(np.array_equal(a["faces"], b["faces"]) and np.array_equal(a["boxes"], b["boxes"]),
                  f"{tid}.npz faces and boxes kept")
            # Outputs agree with each other: joints reproject to keypoints_2d, translation is in them.
            check(np.abs(project(b["joints"].astype(np.float64), b["intrinsics"]) - b["keypoints_2d"]).max() < 1e-2,
                  f"{tid}: keypoints_2d are the joints' projections")
            j = json.load(open(os.path.join(out, tid + ".json")))
            check(j["num_frames"] == FRAMES and len(j["frames"]) == FRAMES, f"{tid}.json has {FRAMES} frames")
            check(glb_ok(os.path.join(out, tid + ".glb")), f"{tid}.glb is a whole GLB file")
            err0 = np.linalg.norm(a["keypoints_2d"] - truth_kp[tid], axis=-1).mean()
            err1 = np.linalg.norm(b["keypoints_2d"] - truth_kp[tid], axis=-1).mean()
            check(err1 < 0.8 * err0, f"{tid}: error to the true 2D keypoints {err0:.2f} -> {err1:.2f} px")
            t = rs["refine"]["tracks"][tid]
            check(t["final"]["total"] < t["initial"]["total"],
                  f"{tid}: objective {t['initial']['total']:.4e} -> {t['final']['total']:.4e}")
            check(t["solver"] == "ceres" and t["iterations"] >= 1, f"{tid}: solver ceres, {t['iterations']} iterations")
            used = t["observed_points"]
            expect = sum(1 for f in tracks[tid] if f for p in f if p[2] >= 0.3)
            check(used == expect, f"{tid}: {used} keypoints used (confidence >= 0.3), expected {expect}")

        before = eval_json(binary, demo, truth_dir, os.path.join(tmp, "before.json"))
        after = eval_json(binary, out, truth_dir, os.path.join(tmp, "after.json"))
        print("eval before:", before)
        print("eval after: ", after)
        for k in ("GA-MPJPE", "FA-MPJPE", "PA-MPJPE", "ACC-NORM"):
            if k in before and k in after:
                check(after[k] <= before[k] * 1.02 + 1e-6, f"eval {k}: {before[k]:.3f} -> {after[k]:.3f} (not worse)")

        # A frame without keypoints stays near the prediction (the prior, weight 10, holds it;
        # its neighbours move to their keypoints, so the path gets a kink there: the paper's
        # weights trade that against the acceleration, weight 1).
        gap = {tid: [None if i == 5 else f for i, f in enumerate(tracks[tid])] for tid in ids}
        kp_gap = os.path.join(tmp, "keypoints_gap.json")
        json.dump({"tracks": gap}, open(kp_gap, "w"))
        out3 = os.path.join(tmp, "refined_gap")
        r = run([binary, "refine", "--run", demo, "--keypoints", kp_gap, "--out", out3, "--quiet"])
        check(r.returncode == 0, f"haptic refine with a frame without keypoints runs ({r.stderr.strip()[-300:]})")
        if r.returncode == 0:
            for tid in ids:
                a = np.load(os.path.join(demo, tid + ".npz"))["joints"]
                b = np.load(os.path.join(out3, tid + ".npz"))["joints"]
                move = np.linalg.norm(a - b, axis=-1).mean(-1)
                others = np.delete(move, 5).mean()
                check(move[5] < others, f"{tid}: the frame without keypoints moved {1000 * move[5]:.2f} mm, "
                                        f"the others {1000 * others:.2f} mm on average")

        # The AdamW baseline runs on the same input (briefly here: the full 1000 steps is --compare's job).
        out2 = os.path.join(tmp, "refined_adamw")
        r = run([binary, "refine", "--run", demo, "--keypoints", kp_path, "--out", out2, "--solver", "adamw",
                 "--iterations", "100", "--quiet"])
        check(r.returncode == 0, f"haptic refine --solver adamw runs ({r.stderr.strip()[-300:]})")
        if r.returncode == 0:
            t = json.load(open(os.path.join(out2, "summary.json")))["refine"]["tracks"][ids[0]]
            check(t["solver"] == "adamw" and t["iterations"] == 100 and t["final"]["total"] < t["initial"]["total"],
                  f"adamw: 100 iterations, objective {t['initial']['total']:.4e} -> {t['final']['total']:.4e}")

        # Bad inputs: one error line naming the file and the place, a non-zero exit, no outputs.
        def bad(name, doc, parts, extra=()):
            p = os.path.join(tmp, name)
            with open(p, "w") as f:
                f.write(doc if isinstance(doc, str) else json.dumps(doc))
            o = os.path.join(tmp, "out_" + name)
            r = run([binary, "refine", "--run", demo, "--keypoints", p, "--out", o, *extra])
            msg = r.stderr.strip()
            check(r.returncode != 0 and all(s in msg for s in parts) and not os.path.exists(o),
                  f"{name}: rejected with {msg[-200:]!r}")

        short = {"tracks": {ids[0]: tracks[ids[0]][:-1]}}
        bad("short.json", short, ["short.json", f'tracks."{ids[0]}"', f"{FRAMES - 1} frames", f"has {FRAMES}"])
        bad("typo.json", {"tracks": {"rigth": tracks[ids[0]]}}, ["typo.json", "no such track"])
        pts = json.loads(json.dumps(tracks[ids[0]]))
        pts[3][7] = [1, 2]
        bad("point.json", {"tracks": {ids[0]: pts}}, ["point.json", f'tracks."{ids[0]}" frame 3 point 7'])
        bad("syntax.json", '{"tracks": {', ["syntax.json", "malformed JSON"])
        r = run([binary, "refine", "--run", demo, "--keypoints", kp_path, "--out", demo])
        check(r.returncode != 0 and "is the --run folder" in r.stderr, "--out equal to --run is refused")
    print(f"{len(failures)} failed")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
