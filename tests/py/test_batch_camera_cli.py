"""`haptic batch` with the world frame of `haptic run`: a JSON manifest of two moving-camera demo
videos (`haptic demo --moving-camera`), one with its true poses as "camera_poses", one with
"camera_motion": "estimate", gives each video the npz arrays, the summary.json camera block and
the GLB of `haptic run` with the same flags, bit for bit; the batch-wide --camera-motion reaches
an entry without camera fields and not the one with poses; summary.json and failures.json name
each video's camera source; a missing pose file fails only its video; a manifest with an unknown
field, a bad format value, poses with the estimate, or camera_poses_scale <= 0 stops the batch
before anything runs with one error line naming the manifest, the entry and the field.
"""
import json
import os
import subprocess
import sys
import tempfile
import zipfile

from checks import check, exit_status

FRAMES = 8  # one window of the demo weights' 8 frames a video
# Byte comparisons run on Vulkan (lavapipe here), as in test_batch_cli.py: the cpu backend is not
# bit-reproducible even between two runs of `haptic run`.
BACKEND = "vulkan"


def run(args):
    return subprocess.run(args, capture_output=True, text=True, timeout=900)


def npz_members(path):
    """Each array member's bytes (the zip itself stamps its write time)."""
    with zipfile.ZipFile(path) as z:
        return {n: z.read(n) for n in z.namelist()}


def same_as_run(batch_dir, run_dir, what):
    npz = sorted(f for f in os.listdir(run_dir) if f.endswith(".npz"))
    check(len(npz) >= 1 and npz == sorted(f for f in os.listdir(batch_dir) if f.endswith(".npz")),
          f"{what}: the same track files as haptic run ({npz})")
    for f in npz:
        a, b = npz_members(os.path.join(batch_dir, f)), npz_members(os.path.join(run_dir, f))
        differ = sorted(n for n in set(a) | set(b) if a.get(n) != b.get(n))
        check(not differ and "world_joints.npy" in a and "cam_T_world.npy" in a and "camera_source.npy" in a,
              f"{what}: {f} arrays bit for bit as haptic run's (differ: {differ})")
        glb = f[:-4] + ".glb"
        check(open(os.path.join(batch_dir, glb), "rb").read() == open(os.path.join(run_dir, glb), "rb").read(),
              f"{what}: {glb} byte for byte (the camera node included)")
    cam_b = json.load(open(os.path.join(batch_dir, "summary.json"))).get("camera")
    cam_r = json.load(open(os.path.join(run_dir, "summary.json"))).get("camera")
    check(cam_b is not None and cam_b == cam_r, f"{what}: summary.json camera block as haptic run's "
                                                f"({(cam_b or {}).get('source')} vs {(cam_r or {}).get('source')})")
    return cam_b or {}


def one_error_line(r, *parts):
    lines = [l for l in r.stderr.splitlines() if l.strip()]
    return (r.returncode != 0 and len(lines) == 1 and lines[0].startswith("haptic: error: ")
            and all(p in lines[0] for p in parts))


def main():
    haptic = os.environ.get("HAPTIC_BIN")
    if not haptic or not os.path.exists(haptic):
        print("SKIP: HAPTIC_BIN (the haptic program) is not set or missing")
        return 77
    with tempfile.TemporaryDirectory() as tmp:
        for seed in (1, 2):
            r = run([haptic, "demo", "--moving-camera", "--seed", str(seed), "--frames", str(FRAMES),
                     "--out", os.path.join(tmp, f"demo{seed}"), "--backend", "cpu", "--no-videos", "-q"])
            check(r.returncode == 0, f"demo --moving-camera --seed {seed} ({r.stderr.strip()[-300:]})")
            if r.returncode != 0:
                return exit_status()
        inputs = {s: os.path.join(tmp, f"demo{s}", "inputs") for s in (1, 2)}
        weights = os.path.join(inputs[1], "demo_weights.safetensors")
        poses = os.path.join(inputs[1], "camera_poses.json")
        common = ["--weights", weights, "--backend", BACKEND, "--no-videos", "-q"]

        # haptic run with each video's flags: the references.
        refs = {"posed": (1, ["--camera-poses", poses, "--camera-poses-format", "json"]),
                "estimated": (2, ["--camera-motion", "estimate"])}
        for name, (seed, flags) in refs.items():
            r = run([haptic, "run", "--video", os.path.join(inputs[seed], "demo_input.mp4"),
                     "--boxes", os.path.join(inputs[seed], "demo_boxes.json"), "--out", os.path.join(tmp, "run_" + name)]
                    + common + flags)
            check(r.returncode == 0, f"haptic run {' '.join(flags)} ({r.stderr.strip()[-300:]})")
            if r.returncode != 0:
                return exit_status()

        # Paths relative to the manifest's folder (tmp), as boxes are.
        def entry(seed, name, **camera):
            e = {"video": f"demo{seed}/inputs/demo_input.mp4", "boxes": f"demo{seed}/inputs/demo_boxes.json",
                 "name": name}
            e.update(camera)
            return e

        manifest = os.path.join(tmp, "videos.json")
        json.dump([entry(1, "posed", camera_poses="demo1/inputs/camera_poses.json", camera_poses_format="json"),
                   entry(2, "estimated", camera_motion="estimate"),
                   entry(2, "default"),  # the batch's --camera-motion estimate
                   entry(1, "still", camera_motion="none"),
                   entry(1, "lost", camera_poses="demo1/inputs/no_such_poses.json")],
                  open(manifest, "w"))
        out = os.path.join(tmp, "batch")
        # The batch-wide estimate: "posed" and "lost" keep their poses, "still" its own none.
        r = run([haptic, "batch", "--manifest", manifest, "--out", out, "--camera-motion", "estimate"] + common)
        check(r.returncode == 0, f"batch runs to the end despite the lost pose file (rc {r.returncode}: "
                                 f"{r.stderr.strip()[-300:]})")
        if r.returncode != 0:
            return exit_status()
        cam = same_as_run(os.path.join(out, "posed"), os.path.join(tmp, "run_posed"), "camera_poses entry")
        check(cam.get("source") == "json" and cam.get("translation_known") is True, f"posed: source {cam.get('source')}")
        cam = same_as_run(os.path.join(out, "estimated"), os.path.join(tmp, "run_estimated"), "camera_motion entry")
        check(cam.get("source") == "estimated", f"estimated: source {cam.get('source')}")
        cam = same_as_run(os.path.join(out, "default"), os.path.join(tmp, "run_estimated"), "batch --camera-motion")
        still = json.load(open(os.path.join(out, "still", "summary.json"))).get("camera", {})
        check(still.get("source") == "identity", f"an entry's camera_motion none wins over the batch's ({still.get('source')})")

        s = json.load(open(os.path.join(out, "summary.json")))
        got = {e["name"]: e.get("camera") for e in s["list"]}
        want = {"posed": "poses: " + poses, "estimated": "estimate", "default": "estimate", "still": "none",
                "lost": "poses: " + os.path.join(inputs[1], "no_such_poses.json")}
        check(got == want, f"summary.json names each video's camera source: {got}")
        check(s["videos"]["done"] == 4 and s["videos"]["failed"] == 1, f"summary counts {s['videos']}")
        fl = json.load(open(os.path.join(out, "failures.json")))
        check(len(fl) == 1 and fl[0]["name"] == "lost" and "no_such_poses.json" in fl[0]["error"]
              and fl[0]["camera"] == want["lost"], f"the missing pose file is its video's failure: {fl}")

        # A rerun finds every video complete (the camera is part of the completion fingerprint).
        r = run([haptic, "batch", "--manifest", manifest, "--out", out, "--camera-motion", "estimate"] + common)
        s = json.load(open(os.path.join(out, "summary.json")))
        check(r.returncode == 0 and s["videos"]["complete"] == 4 and s["videos"]["done"] == 0,
              f"rerun: complete videos skipped {s['videos']}")

        # Manifest mistakes: one error line naming the manifest, the entry and the field; nothing runs.
        bad_cases = {
            "unknown field": ({"camera_pose": "p.json"}, ["[1]", "unknown field \"camera_pose\" (did you mean \"camera_poses\"?"]),
            "bad format": ({"camera_poses": "p.json", "camera_poses_format": "kitti"},
                           ["[1]", "\"camera_poses_format\"", "kitti not in {auto,tum,colmap,json}"]),
            "poses and estimate": ({"camera_poses": "p.json", "camera_motion": "estimate"},
                                   ["[1]", "\"camera_poses\" and \"camera_motion\": \"estimate\" exclude each other"]),
            "scale 0": ({"camera_poses": "p.json", "camera_poses_scale": 0},
                        ["[1]", "\"camera_poses_scale\"", "expected a number > 0"]),
            "scale < 0": ({"camera_poses": "p.json", "camera_poses_scale": -1},
                          ["[1]", "\"camera_poses_scale\"", "expected a number > 0"]),
        }
        for what, (fields, parts) in bad_cases.items():
            bad = os.path.join(tmp, "bad.json")
            json.dump([entry(1, "a"), entry(2, "b", **fields)], open(bad, "w"))
            bad_out = os.path.join(tmp, "bad_out")
            r = run([haptic, "batch", "--manifest", bad, "--out", bad_out] + common)
            check(one_error_line(r, "bad.json", *parts) and not os.path.exists(bad_out),
                  f"{what}: one clear error, exit {r.returncode}, nothing written ({r.stderr.strip()})")
        r = run([haptic, "batch", "--manifest", manifest, "--out", os.path.join(tmp, "bad_out"),
                 "--camera-motion", "sideways"] + common)
        check(r.returncode == 2 and "--camera-motion" in r.stderr, f"a bad --camera-motion is a usage error "
                                                                   f"({r.returncode}: {r.stderr.strip()})")
    return exit_status()


if __name__ == "__main__":
    sys.exit(main())
