"""`haptic eval` against the NumPy metrics of metrics_numpy.py on random tracks written as npz:
every number of the JSON report must agree to 1e-6 relative; bad inputs must fail with a message
that names the file and the array."""
import json
import os
import subprocess
import sys
import tempfile

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import metrics_numpy as ref  # noqa: E402

SEED = 20240611
SCALES = {"mm": 1000.0, "cm": 100.0, "m": 1.0}
FAILURES = []
WORST = [0.0]


def check(cond, msg):
    if not cond:
        FAILURES.append(msg)
        print("FAIL:", msg)


def random_rotation(rng):
    q = rng.normal(size=4)
    q /= np.linalg.norm(q)
    w, x, y, z = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def make_track(rng, frames, p_valid_pred, p_valid_gt, with_kp, kp_conf, pred_valid=None):
    """A smooth random hand trajectory, and a prediction that is a similarity of it plus noise."""
    base = rng.normal(scale=0.04, size=(21, 3))
    t = np.arange(frames)[:, None, None]
    wobble = 0.01 * np.sin(0.1 * t + rng.uniform(0, 6, size=(1, 21, 3)))
    path = np.stack([0.002 * t[:, 0, 0], -0.001 * t[:, 0, 0], 0.6 + 0.0003 * t[:, 0, 0] ** 1.5], -1)[:, None]
    gt = base[None] + wobble + path
    s, r, tr = rng.uniform(0.8, 1.2), random_rotation(rng), rng.normal(scale=0.1, size=3)
    pred = s * gt @ r.T + tr + rng.normal(scale=0.006, size=gt.shape)
    if pred_valid is None:
        pred_valid = rng.uniform(size=frames) < p_valid_pred
    gt_valid = rng.uniform(size=frames) < p_valid_gt
    # Values of invalid frames are never to be read.
    pred[~pred_valid] = np.nan
    pred_file = {"joints": pred.astype(np.float32), "valid": pred_valid,
                 "transl": rng.normal(size=(frames, 3)).astype(np.float32), "side": np.array("right")}
    gt_file = {"joints": gt, "valid": gt_valid.astype(np.uint8)}
    pck = None
    if with_kp:
        kp = rng.uniform(100, 400, size=(frames, 21, 2))
        lo, hi = kp.min(1), kp.max(1)
        boxes = np.concatenate([lo - 10, hi + 10], -1)
        side = np.maximum(boxes[:, 2] - boxes[:, 0], boxes[:, 3] - boxes[:, 1])
        kp_pred = kp + rng.normal(size=kp.shape) * 0.08 * side[:, None, None]
        pred_file["keypoints_2d"] = kp_pred.astype(np.float32)
        gt_file["boxes"] = boxes
        if kp_conf:
            conf = (rng.uniform(size=(frames, 21)) > 0.2) * rng.uniform(0.3, 1, size=(frames, 21))
            gt_file["keypoints_2d"] = np.concatenate([kp, conf[..., None]], -1)
        else:
            conf = np.ones((frames, 21))
            gt_file["keypoints_2d"] = kp
        pck = (pred_file["keypoints_2d"].astype(np.float64), kp, conf, boxes)
    valid = pred_valid & gt_valid
    return pred_file, gt_file, (pred_file["joints"].astype(np.float64), gt, valid, pck)


def close(a, b):
    if a is None or b is None:
        return a is None and b is None
    rel = abs(a - b) / max(abs(b), 1e-12)
    WORST[0] = max(WORST[0], rel)
    return rel <= 1e-6


def run_eval(args):
    return subprocess.run([os.environ["HAPTIC_BIN"], "eval"] + args, capture_output=True, text=True)


def compare(label, tracks, clip, units, pred_arg, gt_arg, tmp):
    out = os.path.join(tmp, label + ".json")
    res = run_eval(["--pred", pred_arg, "--gt", gt_arg, "--clip", str(clip), "--units", units, "--json", out])
    check(res.returncode == 0, f"{label}: haptic eval failed: {res.stderr}")
    if res.returncode != 0:
        return
    report = json.load(open(out))
    scale = SCALES[units]
    per_track = {}
    any_pck = False
    n_clips = n_skipped = 0
    for tid, (pred, gt, valid, pck) in tracks.items():
        clips, skipped = ref.evaluate_track(pred, gt, valid, clip, pck)
        per_track[tid] = (clips, skipped, pck is not None)
        any_pck = any_pck or pck is not None
        n_clips += len(clips)
        n_skipped += skipped
    check(report["units"] == units, f"{label}: units {report['units']}")
    check(report["clips"] == n_clips, f"{label}: clips {report['clips']} != {n_clips}")
    check(report["skipped_clips"] == n_skipped, f"{label}: skipped {report['skipped_clips']} != {n_skipped}")
    want = ref.summarize([c for c, _, _ in per_track.values()], scale, any_pck)
    check(set(report["overall"]) == set(want), f"{label}: overall keys {sorted(report['overall'])}")
    for k, v in want.items():
        check(close(report["overall"].get(k), v), f"{label}: overall {k}: {report['overall'].get(k)} vs {v}")
    check(set(report["tracks"]) == set(tracks), f"{label}: tracks {sorted(report['tracks'])}")
    for tid, (clips, skipped, has_pck) in per_track.items():
        got = report["tracks"].get(tid, {})
        check(got.get("clips") == len(clips) and got.get("skipped_clips") == skipped,
              f"{label}/{tid}: clips {got.get('clips')}/{got.get('skipped_clips')} vs {len(clips)}/{skipped}")
        for k, v in ref.summarize([clips], scale, has_pck).items():
            check(close(got.get(k), v), f"{label}/{tid}: {k}: {got.get(k)} vs {v}")
    print(f"{label}: {n_clips} clips, {n_skipped} skipped, overall "
          + ", ".join(f"{k}={v:.6g}" if v is not None else f"{k}=null" for k, v in want.items()))


def expect_error(label, args, *needles):
    res = run_eval(args)
    check(res.returncode != 0, f"{label}: expected failure, got rc 0")
    for n in needles:
        check(n in res.stderr, f"{label}: message lacks {n!r}: {res.stderr.strip()}")


def main():
    if not os.environ.get("HAPTIC_BIN") or not os.path.exists(os.environ["HAPTIC_BIN"]):
        print("SKIP: HAPTIC_BIN not set (the haptic program was not built)")
        return 77
    rng = np.random.default_rng(SEED)
    print("seed", SEED)
    with tempfile.TemporaryDirectory() as tmp:
        run_dir, gt_dir = os.path.join(tmp, "run"), os.path.join(tmp, "gt")
        os.makedirs(run_dir)
        os.makedirs(gt_dir)
        tracks = {}
        # 130 frames: 60+60+10; 121: 60+61 (one frame left joins); 45: one short clip; "sparse"
        # has one valid frame (its clip is skipped); "gappy" every other frame (no acceleration).
        specs = {"right": (130, 0.9, 0.95, True, True), "left": (121, 0.85, 1.0, False, False),
                 "hand3": (45, 0.95, 0.9, True, False), "sparse": (9, 0.0, 1.0, False, False),
                 "gappy": (20, 0.0, 1.0, False, False)}
        forced_valid = {"sparse": lambda n: np.arange(n) == 4, "gappy": lambda n: np.arange(n) % 2 == 0}
        for tid, (frames, pv, gv, kp, conf) in specs.items():
            forced = forced_valid[tid](frames) if tid in forced_valid else None
            pred_file, gt_file, data = make_track(rng, frames, pv, gv, kp, conf, forced)
            np.savez(os.path.join(run_dir, tid + ".npz"), **pred_file)
            np.savez(os.path.join(gt_dir, tid + ".npz"), **gt_file)
            tracks[tid] = data
        compare("folders_mm", tracks, 60, "mm", run_dir, gt_dir, tmp)
        compare("folders_cm_clip25", tracks, 25, "cm", run_dir, gt_dir, tmp)
        compare("file_m_clip32", {"right": tracks["right"]}, 32, "m",
                os.path.join(run_dir, "right.npz"), os.path.join(gt_dir, "right.npz"), tmp)
        compare("file_vs_gt_folder", {"left": tracks["left"]}, 60, "mm",
                os.path.join(run_dir, "left.npz"), gt_dir, tmp)

        # Bad inputs.
        g = dict(np.load(os.path.join(gt_dir, "left.npz")))
        p_left = os.path.join(run_dir, "left.npz")
        np.savez(os.path.join(tmp, "short.npz"), joints=g["joints"][:-3])
        expect_error("frame_mismatch", ["--pred", p_left, "--gt", os.path.join(tmp, "short.npz")],
                     "short.npz", "left.npz", "joints", "frames")
        np.savez(os.path.join(tmp, "nojoints.npz"), valid=g["valid"])
        expect_error("missing_joints", ["--pred", p_left, "--gt", os.path.join(tmp, "nojoints.npz")],
                     "nojoints.npz", "'joints'")
        np.savez(os.path.join(tmp, "shape.npz"), joints=g["joints"][..., :2])
        expect_error("wrong_shape", ["--pred", p_left, "--gt", os.path.join(tmp, "shape.npz")],
                     "shape.npz", "'joints'", "shape")
        np.savez(os.path.join(tmp, "badvalid.npz"), joints=g["joints"], valid=np.ones(5, bool))
        expect_error("valid_length", ["--pred", p_left, "--gt", os.path.join(tmp, "badvalid.npz")],
                     "badvalid.npz", "'valid'")
        np.savez(os.path.join(tmp, "kpnobox.npz"), joints=g["joints"], keypoints_2d=np.zeros((121, 21, 2)))
        expect_error("keypoints_without_boxes", ["--pred", p_left, "--gt", os.path.join(tmp, "kpnobox.npz")],
                     "kpnobox.npz", "'boxes'")
        np.savez(os.path.join(tmp, "kpbox.npz"), joints=g["joints"], keypoints_2d=np.zeros((121, 21, 2)),
                 boxes=np.tile([0.0, 0.0, 10.0, 10.0], (121, 1)))
        expect_error("pred_without_keypoints", ["--pred", p_left, "--gt", os.path.join(tmp, "kpbox.npz")],
                     "left.npz", "'keypoints_2d'")
        nan_gt = g["joints"].copy()
        nan_gt[7, 3, 1] = np.nan
        np.savez(os.path.join(tmp, "nan.npz"), joints=nan_gt)
        expect_error("nan_in_valid_frame", ["--pred", p_left, "--gt", os.path.join(tmp, "nan.npz")],
                     "nan.npz", "'joints'", "frame 7")
        extra_gt = os.path.join(tmp, "gt_extra")
        os.makedirs(extra_gt)
        for tid in tracks:
            os.link(os.path.join(gt_dir, tid + ".npz"), os.path.join(extra_gt, tid + ".npz"))
        np.savez(os.path.join(extra_gt, "ghost.npz"), joints=g["joints"])
        expect_error("unmatched_gt_track", ["--pred", run_dir, "--gt", extra_gt], "ghost")
        expect_error("clip_too_short", ["--pred", p_left, "--gt", os.path.join(gt_dir, "left.npz"), "--clip", "1"],
                     "--clip")
        res = run_eval(["--pred", p_left, "--gt", os.path.join(gt_dir, "left.npz")])
        check(res.returncode == 0 and "overall" in res.stdout and "GA-MPJPE" in res.stdout,
              f"table on stdout: {res.stdout!r} {res.stderr!r}")
    if FAILURES:
        print(f"{len(FAILURES)} failure(s); rerun with seed {SEED}")
        return 1
    print(f"all numbers agree to 1e-6 relative (worst {WORST[0]:.2e})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
