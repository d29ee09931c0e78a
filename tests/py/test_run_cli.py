"""End to end: `haptic demo` writes every output file whole, with the right frame count, on
both backends; and every kind of bad input to `haptic run` gives one clear error line, a
non-zero exit and no output files (SPEC §5, issue 5).
"""
import json
import os
import shutil
import struct
import subprocess
import sys
import tempfile

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import safetensors_file  # noqa: E402

try:
    import cv2
except ImportError:  # python3-opencv; only the video checks need it
    cv2 = None

FRAMES = 16
failures = []


def check(cond, what):
    print(("ok   " if cond else "FAIL ") + what)
    if not cond:
        failures.append(what)


def run(args, env=None):
    e = dict(os.environ)
    e.update(env or {})
    return subprocess.run(args, capture_output=True, text=True, env=e, timeout=600)


def video_frames(path):
    cap = cv2.VideoCapture(path)
    n = 0
    while cap.read()[0]:
        n += 1
    return n


def glb_json(path):
    with open(path, "rb") as f:
        data = f.read()
    magic, version, length = struct.unpack("<4sII", data[:12])
    assert magic == b"glTF" and version == 2 and length == len(data), "bad GLB header"
    n, kind = struct.unpack("<I4s", data[12:20])
    assert kind == b"JSON"
    return json.loads(data[20:20 + n])


def check_outputs(out, backend):
    summary = json.load(open(os.path.join(out, "summary.json")))
    check(summary["frames"] == FRAMES, f"{backend}: summary.json frames = {summary['frames']}")
    check(summary["backend"] == backend, f"{backend}: summary.json backend")
    for t in summary["tracks"]:
        tid = t["id"]
        z = np.load(os.path.join(out, tid + ".npz"))
        shapes = {"valid": (FRAMES,), "boxes": (FRAMES, 4), "global_orient": (FRAMES, 3, 3),
                  "hand_pose": (FRAMES, 15, 3, 3), "betas": (FRAMES, 10), "pred_cam": (FRAMES, 3),
                  "depth": (FRAMES,), "transl": (FRAMES, 3), "joints": (FRAMES, 21, 3),
                  "vertices": (FRAMES, 778, 3), "keypoints_2d": (FRAMES, 21, 2),
                  "faces": (1538, 3), "intrinsics": (4,)}
        for k, s in shapes.items():
            check(k in z and z[k].shape == s, f"{backend}: {tid}.npz {k} {z[k].shape if k in z else 'missing'}")
        check(str(z["side"]) == t["side"], f"{backend}: {tid}.npz side = {z['side']}")
        check(z["valid"].dtype == np.bool_ and z["faces"].dtype == np.int64, f"{backend}: {tid}.npz dtypes")
        check(np.all(np.isfinite(z["vertices"])) and np.all(z["transl"][:, 2] > 0),
              f"{backend}: {tid}.npz finite, in front of the camera")
        # Reprojection of the camera-space joints gives the saved 2D keypoints (SPEC §4).
        fx, fy, cx, cy = z["intrinsics"]
        j = z["joints"]
        uv = np.stack([fx * j[..., 0] / j[..., 2] + cx, fx * j[..., 1] / j[..., 2] + cy], -1)
        check(np.abs(uv - z["keypoints_2d"]).max() < 1e-3, f"{backend}: {tid} keypoints_2d = projected joints")
        js = json.load(open(os.path.join(out, tid + ".json")))
        check(len(js["frames"]) == FRAMES, f"{backend}: {tid}.json has {len(js['frames'])} frames")
        g = glb_json(os.path.join(out, tid + ".glb"))
        check(len(g.get("meshes", [])) >= 1 and len(g.get("animations", [])) >= 1,
              f"{backend}: {tid}.glb has a mesh and an animation")
        if cv2 is not None:
            n = video_frames(os.path.join(out, tid + "_side.mp4"))
            check(n == FRAMES, f"{backend}: {tid}_side.mp4 has {n} frames")
    if cv2 is not None:
        n = video_frames(os.path.join(out, "overlay.mp4"))
        check(n == FRAMES, f"{backend}: overlay.mp4 has {n} frames")
    leftovers = [f for f in os.listdir(out) if "tmp" in f]
    check(not leftovers, f"{backend}: no temporary files left ({leftovers})")


def expect_refused(name, args, tmp, needle):
    out = os.path.join(tmp, "bad_" + name)
    r = run(args + ["--out", out, "--quiet"])
    lines = [l for l in r.stderr.splitlines() if l.strip()]
    ok = (r.returncode not in (0,) and r.returncode > 0 and len(lines) == 1 and
          lines[0].startswith("haptic: error:") and needle in lines[0])
    check(ok, f"refused {name}: exit {r.returncode}: {' | '.join(lines)[:300]}")
    files = [] if not os.path.exists(out) else os.listdir(out)
    check(not files, f"refused {name}: no outputs ({files})")


def main():
    haptic = os.environ.get("HAPTIC_BIN")
    if not haptic or not os.path.exists(haptic):
        print("SKIP: HAPTIC_BIN (the haptic program) is not set or missing")
        return 77
    tmp = tempfile.mkdtemp(prefix="haptic_run_cli_")
    try:
        for backend in ("vulkan", "cpu"):
            out = os.path.join(tmp, "demo_" + backend)
            r = run([haptic, "demo", "--out", out, "--frames", str(FRAMES), "--backend", backend, "--quiet"])
            check(r.returncode == 0, f"demo --backend {backend} exits 0 ({r.stderr.strip()[-300:]})")
            check("RANDOM weights" in r.stderr, f"demo --backend {backend} says its weights are random")
            if r.returncode == 0:
                check_outputs(out, backend)

        inputs = os.path.join(tmp, "demo_vulkan", "inputs")
        video = os.path.join(inputs, "demo_input.mp4")
        boxes = os.path.join(inputs, "demo_boxes.json")
        weights = os.path.join(inputs, "demo_weights.safetensors")
        base = [haptic, "run", "--backend", "cpu", "--no-videos"]
        good = {"--video": video, "--boxes": boxes, "--weights": weights}

        def args(**over):
            a = dict(good)
            a.update({"--" + k.replace("_", "-"): v for k, v in over.items()})
            out = list(base)
            for k, v in a.items():
                out += [k, v]
            return out

        bj = json.load(open(boxes))

        def boxes_file(name, data=None, text=None):
            p = os.path.join(tmp, name)
            with open(p, "w") as f:
                f.write(text if text is not None else json.dumps(data))
            return p

        empty = os.path.join(tmp, "empty_folder")
        os.makedirs(empty, exist_ok=True)
        expect_refused("missing video", args(video=os.path.join(tmp, "nope.mp4")), tmp, "nope.mp4")
        expect_refused("empty folder", args(video=empty), tmp, "empty_folder")
        not_video = boxes_file("not_a_video.mp4", text="this is not a video")
        expect_refused("unreadable video", args(video=not_video), tmp, "not_a_video.mp4")
        expect_refused("malformed boxes", args(boxes=boxes_file("malformed.json", text='{"tracks": [')),
                       tmp, "malformed.json")
        short = json.loads(json.dumps(bj))
        short["tracks"][0]["boxes"] = short["tracks"][0]["boxes"][:-3]
        expect_refused("box count", args(boxes=boxes_file("short.json", short)), tmp, "short.json")
        outside = json.loads(json.dumps(bj))
        outside["tracks"][0]["boxes"][2] = [5000, 5000, 5100, 5100]
        expect_refused("box outside the frame", args(boxes=boxes_file("outside.json", outside)), tmp, "outside")
        zero = json.loads(json.dumps(bj))
        zero["tracks"][0]["boxes"][1] = [10, 10, 10, 40]
        expect_refused("zero-size box", args(boxes=boxes_file("zero.json", zero)), tmp, "zero.json")
        side = json.loads(json.dumps(bj))
        side["tracks"][0]["side"] = "middle"
        expect_refused("unknown side", args(boxes=boxes_file("side.json", side)), tmp, "side")
        csv = boxes_file("bad.csv", text="0,right,right,1,2,3\n")
        expect_refused("malformed CSV", args(boxes=csv), tmp, "bad.csv")
        expect_refused("missing weights", args(weights=os.path.join(tmp, "none.safetensors")), tmp,
                       "none.safetensors")
        with open(weights, "rb") as f:
            data = f.read()
        trunc = os.path.join(tmp, "truncated.safetensors")
        with open(trunc, "wb") as f:
            f.write(data[: len(data) // 2])
        expect_refused("truncated weights", args(weights=trunc), tmp, "truncated.safetensors")
        tensors, meta = safetensors_file.read(weights)
        wrong = dict(tensors)
        wrong["backbone.last_norm.weight"] = np.ones(7, np.float32)
        mism = os.path.join(tmp, "mismatched.safetensors")
        safetensors_file.write(mism, wrong, meta)
        expect_refused("mismatched weights", args(weights=mism), tmp, "backbone.last_norm.weight")
        no_hand = {k: v for k, v in tensors.items() if not k.startswith("mano.")}
        nh = os.path.join(tmp, "no_hand.safetensors")
        safetensors_file.write(nh, no_hand, meta)
        expect_refused("no hand model", args(weights=nh), tmp, "--mano")
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    print(f"{len(failures)} failed" if failures else "PASS")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
