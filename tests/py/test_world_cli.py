"""End to end (issue 18): `haptic run --camera-poses FILE` writes the world outputs on both
backends (Vulkan and the CPU path): world_joints, world_vertices, world_transl and cam_T_world in
the npz and json equal the camera-space outputs moved by the given poses to float precision, the
GLB's camera node is animated, the world side view is written for a moving camera, summary.json
records the camera; a run without poses has world outputs equal to the camera ones; bad pose files
give one error line naming the file and line; `haptic eval` reports W-MPJPE.
"""
import json
import os
import shutil
import struct
import subprocess
import sys
import tempfile

import numpy as np
from checks import check, failures

try:
    import cv2
except ImportError:  # python3-opencv; only the video check needs it
    cv2 = None

FRAMES = 8


def run(args):
    return subprocess.run(args, capture_output=True, text=True, timeout=900)


def glb_json(path):
    with open(path, "rb") as f:
        data = f.read()
    n, kind = struct.unpack("<I4s", data[12:20])
    assert data[:4] == b"glTF" and kind == b"JSON"
    return json.loads(data[20:20 + n])


def rotation(axis, angle):
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * k @ k


def quat_xyzw(R):
    # Shepperd's method (R is a proper rotation with trace > -1 here).
    w = np.sqrt(max(0.0, 1 + np.trace(R))) / 2
    return np.array([(R[2, 1] - R[1, 2]) / (4 * w), (R[0, 2] - R[2, 0]) / (4 * w), (R[1, 0] - R[0, 1]) / (4 * w), w])


def camera_path(n):
    """world_T_cam per frame: a camera walking and turning (the TUM convention)."""
    out = []
    for f in range(n):
        T = np.eye(4)
        T[:3, :3] = rotation([0.2, 1.0, 0.3], 0.1 + 0.08 * f)
        T[:3, 3] = [0.05 * f, -0.02 * f, 0.3 - 0.01 * f]
        out.append(T)
    return out


def write_tum(path, world_T_cam, fmt="%.17g"):
    with open(path, "w") as f:
        f.write("# timestamp tx ty tz qx qy qz qw\n")
        for i, T in enumerate(world_T_cam):
            vals = [i / 30.0] + list(T[:3, 3]) + list(quat_xyzw(T[:3, :3]))
            f.write(" ".join(fmt % v for v in vals) + "\n")


def world_of(cam_T_world, pts):
    """x_world = R^T (x_cam - t), in float64, per frame: pts (T, n, 3)."""
    R, t = cam_T_world[:, :3, :3], cam_T_world[:, :3, 3]
    return np.einsum("fji,fnj->fni", R, pts.astype(np.float64) - t[:, None, :])


def check_world_run(out, backend, cam_T_world, source, videos):
    summary = json.load(open(os.path.join(out, "summary.json")))
    cam = summary.get("camera", {})
    check(cam.get("source") == source and cam.get("units") == "metres" and cam.get("translation_known") is True,
          f"{backend}: summary.json camera {cam.get('source')} {cam.get('units')}")
    check(cam.get("moves") is True and cam.get("filled_frames") == 0 and len(cam.get("support", [])) == FRAMES,
          f"{backend}: summary.json camera moves, nothing filled, support per frame")
    for t in summary["tracks"]:
        tid = t["id"]
        z = np.load(os.path.join(out, tid + ".npz"))
        shapes = {"world_joints": (FRAMES, 21, 3), "world_vertices": (FRAMES, 778, 3), "world_transl": (FRAMES, 3),
                  "cam_T_world": (FRAMES, 4, 4)}
        for k, s in shapes.items():
            check(k in z and z[k].shape == s and z[k].dtype == np.float32,
                  f"{backend}: {tid}.npz {k} {z[k].shape if k in z else 'missing'} float32")
        check(str(z["camera_source"]) == source, f"{backend}: {tid}.npz camera_source = {z['camera_source']}")
        check(np.array_equal(z["cam_T_world"], cam_T_world.astype(np.float32)),
              f"{backend}: {tid}.npz cam_T_world = the given poses (float32)")
        # Float precision: the world value is computed in double from the float camera value and
        # rounded once, so it is within half an ulp of the exact image; 2^-23 relative to the
        # larger of the two points' norms bounds that with room for the pose's own rounding.
        for cam_key, world_key in (("joints", "world_joints"), ("vertices", "world_vertices")):
            want = world_of(cam_T_world, z[cam_key])
            bound = 2.0 ** -23 * (np.linalg.norm(z[cam_key], axis=-1) + np.linalg.norm(want, axis=-1))[..., None]
            err = np.abs(z[world_key].astype(np.float64) - want)
            check(np.all(err <= bound), f"{backend}: {tid} {world_key} = inverse(cam_T_world) {cam_key} "
                                        f"(max error {err.max():.3g} m, max bound {bound.max():.3g})")
        want_t = world_of(cam_T_world, z["transl"][:, None, :])[:, 0]
        check(np.abs(z["world_transl"] - want_t).max() <= 1e-6, f"{backend}: {tid} world_transl")
        js = json.load(open(os.path.join(out, tid + ".json")))
        f3 = js["frames"][3]
        check(np.array_equal(np.array(f3["world_joints"], np.float32), z["world_joints"][3]) and
              np.array_equal(np.array(f3["cam_T_world"], np.float32), z["cam_T_world"][3]),
              f"{backend}: {tid}.json world_joints and cam_T_world = the npz's")
        g = glb_json(os.path.join(out, tid + ".glb"))
        cams = [i for i, n in enumerate(g["nodes"]) if "camera" in n]
        paths = {c["target"]["path"] for a in g.get("animations", []) for c in a["channels"]
                 if cams and c["target"].get("node") == cams[0]}
        check(len(cams) == 1 and paths == {"rotation", "translation"},
              f"{backend}: {tid}.glb camera node animated ({paths})")
        side = os.path.join(out, tid + "_world_side.mp4")
        if videos:
            check(os.path.exists(side), f"{backend}: {tid}_world_side.mp4 written for a moving camera")
            if cv2 is not None and os.path.exists(side):
                cap = cv2.VideoCapture(side)
                n = 0
                while cap.read()[0]:
                    n += 1
                check(n == FRAMES, f"{backend}: {tid}_world_side.mp4 has {n} frames")


def expect_refused(name, args, out, needles):
    r = run(args + ["--out", out, "--quiet"])
    lines = [l for l in r.stderr.splitlines() if l.strip()]
    ok = r.returncode > 0 and len(lines) == 1 and lines[0].startswith("haptic: error:") and \
        all(n in lines[0] for n in needles)
    check(ok, f"refused {name}: exit {r.returncode}: {' | '.join(lines)[:300]}")
    check(not os.path.exists(out) or not os.listdir(out), f"refused {name}: no outputs")


def main():
    haptic = os.environ.get("HAPTIC_BIN")
    if not haptic or not os.path.exists(haptic):
        print("SKIP: HAPTIC_BIN (the haptic program) is not set or missing")
        return 77
    tmp = tempfile.mkdtemp(prefix="haptic_world_")
    try:
        demo = os.path.join(tmp, "demo")
        r = run([haptic, "demo", "--out", demo, "--frames", str(FRAMES), "--backend", "cpu", "--quiet", "--no-videos"])
        check(r.returncode == 0, f"demo exits 0 ({r.stderr.strip()[-300:]})")
        if r.returncode != 0:
            return 1
        # No poses: the world is the camera frame, value for value.
        for tid in ("right", "left"):
            z = np.load(os.path.join(demo, tid + ".npz"))
            same = all(np.array_equal(z["world_" + k], z[k]) for k in ("joints", "vertices", "transl"))
            check(same and np.array_equal(z["cam_T_world"], np.broadcast_to(np.eye(4, dtype=np.float32), (FRAMES, 4, 4)))
                  and str(z["camera_source"]) == "identity", f"no poses: {tid} world = camera, cam_T_world = I")
        check(json.load(open(os.path.join(demo, "summary.json")))["camera"]["moves"] is False, "no poses: camera still")

        inputs = os.path.join(demo, "inputs")
        common = ["--video", os.path.join(inputs, "demo_input.mp4"), "--boxes", os.path.join(inputs, "demo_boxes.json"),
                  "--weights", os.path.join(inputs, "demo_weights.safetensors")]
        world_T_cam = camera_path(FRAMES)
        cam_T_world = np.stack([np.linalg.inv(T) for T in world_T_cam])
        tum = os.path.join(tmp, "traj.txt")
        write_tum(tum, world_T_cam)
        for backend, videos in (("vulkan", False), ("cpu", True)):
            out = os.path.join(tmp, "run_" + backend)
            r = run([haptic, "run"] + common + ["--camera-poses", tum, "--backend", backend, "--out", out, "--quiet"] +
                    ([] if videos else ["--no-videos"]))
            check(r.returncode == 0, f"{backend}: run --camera-poses exits 0 ({r.stderr.strip()[-300:]})")
            if r.returncode == 0:
                check_world_run(out, backend, cam_T_world, "tum", videos)

        # JSON with a gap: filled, noted on stderr, marked in summary.json.
        poses = [m.tolist() for m in cam_T_world]
        poses[4] = None
        pj = os.path.join(tmp, "poses.json")
        json.dump(poses, open(pj, "w"))
        out = os.path.join(tmp, "run_json")
        r = run([haptic, "run"] + common + ["--camera-poses", pj, "--backend", "cpu", "--no-videos", "--out", out])
        check(r.returncode == 0 and "1 of 8 frames had no camera pose and were filled in" in r.stderr,
              f"json with a gap: filled and noted ({r.stderr.strip()[-200:]})")
        if r.returncode == 0:
            cam = json.load(open(os.path.join(out, "summary.json")))["camera"]
            check(cam["source"] == "json" and cam["filled"][4] == 1 and cam["filled_frames"] == 1,
                  f"json with a gap: summary.json filled {cam['filled']}")

        # Bad pose files: one error line naming the file, the line or entry, what was expected.
        bad = os.path.join(tmp, "bad.txt")
        with open(bad, "w") as f:
            f.write("0 0 0 0 0 0 0 1\n0.1 0 0 0 0 0 0 2\n")
        base = [haptic, "run"] + common + ["--backend", "cpu", "--no-videos", "--camera-poses"]
        expect_refused("bad quaternion", base + [bad, "--camera-poses-match", "time"], os.path.join(tmp, "bad1"),
                       ["bad.txt line 2", "norm 2", "unit quaternion"])
        two = os.path.join(tmp, "two.txt")
        write_tum(two, world_T_cam[:2])
        expect_refused("wrong count", base + [two], os.path.join(tmp, "bad2"),
                       ["two.txt", "2 poses for a video of 8 frames", "one line per frame"])
        short = os.path.join(tmp, "short.json")
        json.dump(poses[:3], open(short, "w"))
        expect_refused("short json", base + [short], os.path.join(tmp, "bad3"),
                       ["short.json", "holds 3 poses for a video of 8 frames"])
        expect_refused("missing file", base + [os.path.join(tmp, "nope.txt")], os.path.join(tmp, "bad4"),
                       ["nope.txt", "cannot be opened"])

        # eval: W-MPJPE beside the camera-frame scores. Ground truth = the prediction's camera
        # joints with the same poses: every score 0; with no camera motion (identity poses) the
        # camera-frame scores stay 0 while W-MPJPE sees the world difference.
        pred = os.path.join(tmp, "run_cpu", "right.npz")
        z = np.load(pred)
        gt_same = os.path.join(tmp, "gt_same.npz")
        np.savez(gt_same, joints=z["joints"], cam_T_world=cam_T_world.astype(np.float32))
        gt_still = os.path.join(tmp, "gt_still.npz")
        np.savez(gt_still, joints=z["joints"], cam_T_world=np.broadcast_to(np.eye(4, dtype=np.float32), (FRAMES, 4, 4)))
        for name, gt, zero in (("same poses", gt_same, True), ("still camera", gt_still, False)):
            js = os.path.join(tmp, f"eval_{name.replace(' ', '_')}.json")
            r = run([haptic, "eval", "--pred", pred, "--gt", gt, "--json", js])
            check(r.returncode == 0 and "W-MPJPE" in r.stdout, f"eval {name}: W-MPJPE in the table ({r.stderr[-200:]})")
            if r.returncode == 0:
                o = json.load(open(js))["overall"]
                w = o.get("W-MPJPE")
                # mm; float32 points of about 1 m: ~1e-4 mm of rounding.
                ok = w is not None and o["GA-MPJPE"] < 1e-3 and ((w < 1e-3) if zero else (w > 1.0))
                check(ok, f"eval {name}: GA-MPJPE {o['GA-MPJPE']:.3g} mm, W-MPJPE {w} mm")
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    print(f"{len(failures)} failed" if failures else "PASS")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
