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
from checks import check, failures

try:
    import cv2
except ImportError:  # python3-opencv; only the video checks need it
    cv2 = None

FRAMES = 16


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


def help_entry(text, opt):
    """An option's entry in CLI11's help: its line and the wrapped description lines after it."""
    out, inside = [], False
    for line in text.splitlines():
        st = line.strip()
        if st.startswith("-"):
            inside = st.startswith(opt + " ") or st.startswith(opt + ",") or st == opt or \
                any(part.strip().split(" ")[0] == opt for part in st.split(","))
        elif not st:
            inside = False
        if inside:
            out.append(st)
    return " ".join(out)


def one_error(r, needle, code=None):
    """The run failed with exactly one `haptic: error:` line that contains `needle`."""
    lines = [l for l in r.stderr.splitlines() if l.strip()]
    errs = [l for l in lines if l.startswith("haptic: error:")]
    ok = r.returncode != 0 and len(errs) == 1 and needle in errs[0] and (code is None or r.returncode == code)
    return ok, f"exit {r.returncode}: {' | '.join(lines)[:400]}"


def issue15(haptic, tmp, video, boxes, weights, bj):
    """The program as a new user meets it (issue 15): defaults, messages, outputs."""
    common = ["--video", video, "--boxes", boxes, "--weights", weights]
    fast = ["--box-smoothing", "none", "--no-videos"]

    def out_dir(name):
        return os.path.join(tmp, "i15_" + name)

    def write(name, data=None, text=None):
        p = os.path.join(tmp, name)
        with open(p, "w") as f:
            f.write(text if text is not None else json.dumps(data))
        return p

    # 1. --backend auto is the default: on a machine whose only Vulkan device is lavapipe it
    # picks the CPU path and says why; --help states every default.
    out = out_dir("auto")
    r = run([haptic, "run"] + common + fast + ["--out", out])
    s = json.load(open(os.path.join(out, "summary.json"))) if r.returncode == 0 else {}
    note = [l for l in r.stderr.splitlines() if l.startswith("haptic: backend ")]
    check(r.returncode == 0 and len(note) == 1 and "auto:" in note[0],
          f"run without --backend: the choice and why on stderr ({note} rc {r.returncode} {r.stderr[-200:]})")
    devs = run([haptic, "devices"]).stdout
    only_cpu = "(cpu)" in devs and not any(t in devs for t in ("(discrete)", "(integrated)", "(virtual)"))
    if only_cpu:
        check(s.get("backend") == "cpu" and "CPU device" in s.get("backend_choice", ""),
              f"only CPU Vulkan devices: auto chose the CPU path ({s.get('backend')}, {s.get('backend_choice')})")
    h = run([haptic, "run", "--help"]).stdout
    for opt in ("--backend", "--window", "--video-size", "--box-scale", "--box-smoothing", "--uplift", "--fx",
                "--cx", "--mano", "--device", "--no-videos", "--force", "--skip-bad-images"):
        line = help_entry(h, opt)
        check("default" in line, f"run --help states the default of {opt}: {line.strip()[:160]}")
    check("at least half" in h and "interpolat" in h, "run --help states the gap rule")
    for cmd in ("batch", "demo", "forward", "mano"):
        hc = run([haptic, cmd, "--help"]).stdout
        line = help_entry(hc, "--backend")
        check("auto (default" in line, f"{cmd} --help: --backend auto is the default: {line.strip()[:120]}")

    # 3. An unwritable --out is refused before anything is decoded (the video here does not even
    # exist, and the error is about --out), with the system's reason.
    missing_video = os.path.join(tmp, "no_such_video.mp4")
    a_file = write("i15_a_file", text="x")
    for name, o, needle in (("existing file", a_file, "exists and is not a folder"),
                            ("under /proc", "/proc/haptic_x/out", "/proc"),
                            ("empty", "", "empty path")):
        r = run([haptic, "run", "--video", missing_video, "--boxes", boxes, "--weights", weights, "--out", o] + fast)
        ok, why = one_error(r, needle)
        check(ok and "--out" in r.stderr and "no_such_video" not in r.stderr, f"unwritable --out ({name}) first: {why}")
    r = run([haptic, "run"] + common + fast + ["--out", "/proc/haptic_x/out", "-q"])
    check("(" in r.stderr and ("No such file" in r.stderr or "denied" in r.stderr or "not permitted" in r.stderr),
          f"--out under /proc: the errno text: {r.stderr.strip()[:200]}")

    # 4. Bad intrinsics on the command line.
    for flag, v in (("--fx", "0"), ("--fx", "nan"), ("--fx", "-100"), ("--fy", "inf"), ("--cx", "nan"), ("--cy", "inf")):
        r = run([haptic, "run"] + common + fast + ["--out", out_dir("bad_k"), flag, v])
        ok, why = one_error(r, flag, 2)
        check(ok and not os.path.exists(out_dir("bad_k")), f"{flag} {v} refused (exit 2): {why}")

    # 5. Unknown keys in the boxes JSON at every level, with the nearest known one.
    typo = json.loads(json.dumps(bj))
    typo["intrinsic"] = typo.pop("intrinsics")
    t2 = json.loads(json.dumps(bj))
    t2["tracks"][0]["boxs"] = t2["tracks"][0].pop("boxes")
    t3 = json.loads(json.dumps(bj))
    t3["intrinsics"]["fz"] = 5
    for name, data, key, near in (("top", typo, "intrinsic", "intrinsics"), ("track", t2, "boxs", "boxes"),
                                  ("intrinsics", t3, "fz", "fx")):
        r = run([haptic, "run", "--video", video, "--boxes", write(f"i15_keys_{name}.json", data),
                 "--weights", weights, "--out", out_dir("keys")] + fast)
        ok, why = one_error(r, f'"{key}"')
        check(ok and f'"{near}"' in r.stderr, f"unknown key at {name} level named with '{near}': {why}")

    # 6. A video cut short (AVI whose header declares its frames) is told apart from a boxes
    # file that is too long.
    if cv2 is not None:
        frames = []
        cap = cv2.VideoCapture(video)
        while True:
            ok, f = cap.read()
            if not ok:
                break
            frames.append(f)
        avi = os.path.join(tmp, "i15.avi")
        wr = cv2.VideoWriter(avi, cv2.VideoWriter_fourcc(*"MJPG"), 12, (frames[0].shape[1], frames[0].shape[0]))
        for f in frames:
            wr.write(f)
        wr.release()
        data = open(avi, "rb").read()
        cut = os.path.join(tmp, "i15_cut.avi")
        open(cut, "wb").write(data[:len(data) // 2])
        r = run([haptic, "run", "--video", cut, "--boxes", boxes, "--weights", weights, "--out", out_dir("cut")] + fast)
        ok, why = one_error(r, "i15_cut.avi")
        check(ok and "decoding stopped at frame" in r.stderr and "declares" in r.stderr,
              f"a cut video is named with the frame where decoding stopped: {why}")
        longer = json.loads(json.dumps(bj))
        for t in longer["tracks"]:
            t["boxes"] = t["boxes"] + t["boxes"][-2:]
        r = run([haptic, "run", "--video", avi, "--boxes", write("i15_long.json", longer), "--weights", weights,
                 "--out", out_dir("long")] + fast)
        ok, why = one_error(r, "i15_long.json")
        check(ok and "decoding stopped" not in r.stderr, f"a boxes file too long is blamed on the boxes: {why}")

        # 9. A truncated JPEG in an image folder: named, and stops; --skip-bad-images marks the
        # frame invalid instead.
        folder = os.path.join(tmp, "i15_jpegs")
        os.makedirs(folder, exist_ok=True)
        for i, f in enumerate(frames):
            cv2.imwrite(os.path.join(folder, f"{i:04d}.jpg"), f)
        bad = os.path.join(folder, "0003.jpg")
        raw = open(bad, "rb").read()
        open(bad, "wb").write(raw[: len(raw) * 2 // 3])
        r = run([haptic, "run", "--video", folder, "--boxes", boxes, "--weights", weights, "--out", out_dir("jpg")] + fast)
        ok, why = one_error(r, "0003.jpg")
        check(ok and "cut short" in r.stderr and not os.path.exists(out_dir("jpg")),
              f"a truncated JPEG is named and stops the run: {why}")
        r = run([haptic, "run", "--video", folder, "--boxes", boxes, "--weights", weights, "--out", out_dir("jpg2"),
                 "--skip-bad-images", "-q"] + fast)
        check(r.returncode == 0, f"--skip-bad-images runs ({r.stderr.strip()[-200:]})")
        if r.returncode == 0:
            z = np.load(os.path.join(out_dir("jpg2"), bj["tracks"][0]["id"] + ".npz"))
            check(not z["valid"][3] and z["valid"].sum() == len(frames) - 1,
                  f"--skip-bad-images: only frame 3 invalid ({z['valid'].astype(int).tolist()})")

    # 7. The run folder is one unit.
    foreign = out_dir("foreign")
    os.makedirs(foreign, exist_ok=True)
    write(os.path.join("i15_foreign", "mine.txt"), text="user data")
    r = run([haptic, "run"] + common + fast + ["--out", foreign])
    ok, why = one_error(r, "--force")
    check(ok and os.path.exists(os.path.join(foreign, "mine.txt")), f"a foreign non-empty --out is refused: {why}")
    r = run([haptic, "run"] + common + fast + ["--out", foreign, "--force", "-q"])
    check(r.returncode == 0 and not os.path.exists(os.path.join(foreign, "mine.txt")), "--force replaces it")
    reuse = out_dir("reuse")
    r = run([haptic, "run"] + common + fast + ["--out", reuse, "-q"])
    ids = [t["id"] for t in bj["tracks"]]
    check(r.returncode == 0 and all(os.path.exists(os.path.join(reuse, i + ".npz")) for i in ids), "first run: every track")
    open(os.path.join(reuse, ".%s_side.tmp.1.2.mp4" % ids[-1]), "w").write("orphan")
    stale = os.path.join(tmp, ".i15_reuse.partial.999999999")
    os.makedirs(stale, exist_ok=True)
    write(os.path.join(".i15_reuse.partial.999999999", "x.npz"), text="stale")
    one = json.loads(json.dumps(bj))
    one["tracks"] = one["tracks"][:1]
    r = run([haptic, "run", "--video", video, "--boxes", write("i15_one.json", one), "--weights", weights,
             "--out", reuse, "-q"] + fast)
    left = sorted(os.listdir(reuse))
    check(r.returncode == 0 and not any(f.startswith(ids[-1] + ".") for f in left) and
          not any("tmp" in f for f in left), f"a rerun replaces the whole folder: {left}")
    check(not os.path.exists(stale), "a dead run's staging folder is removed")
    check(not [f for f in os.listdir(tmp) if f.startswith(".i15_reuse.partial.")], "no staging folder left")

    # 8. --window.
    for w, needle in (("1", "T >= 2"), ("0", "expected"), ("-3", "expected")):
        r = run([haptic, "run"] + common + fast + ["--out", out_dir("w"), "--window", w])
        ok, why = one_error(r, "--window")
        check(ok and needle in r.stderr and "300" not in r.stderr, f"--window {w} refused: {why}")
    r = run([haptic, "run"] + common + fast + ["--out", out_dir("w31"), "--window", "31"])
    ok, why = one_error(r, "2..30")
    check(ok, f"--window 31: the real range: {why}")
    r = run([haptic, "run"] + common + fast + ["--out", out_dir("w1"), "--window", "1", "--uplift", "weak2full", "-q"])
    check(r.returncode == 0 and json.load(open(os.path.join(out_dir("w1"), "summary.json")))["window"] == 1,
          f"--window 1 with weak2full runs and summary.json records T = 1 ({r.stderr.strip()[-200:]})")
    check(s.get("window") == 8, f"summary.json records the default T = 8 ({s.get('window')})")

    # 10. Absolute paths in summary.json, also for a run started with relative ones.
    rel = subprocess.run([haptic, "run", "--video", os.path.relpath(video, tmp), "--boxes", os.path.relpath(boxes, tmp),
                          "--weights", os.path.relpath(weights, tmp), "--out", "i15_rel", "-q"] + fast,
                         cwd=tmp, capture_output=True, text=True, timeout=600)
    srel = json.load(open(os.path.join(tmp, "i15_rel", "summary.json"))) if rel.returncode == 0 else {}
    paths = [srel.get("video", ""), srel.get("boxes", ""), srel.get("weights", {}).get("path", "")]
    check(rel.returncode == 0 and all(os.path.isabs(p) and os.path.exists(p) for p in paths),
          f"summary.json paths are absolute: {paths}")

    # 11. Parser edges: one error style, exit 2, suggestions, plain ranges.
    for args, needle in ((["runn"], "did you mean 'run'"), (["run", "--vidoe", video], "did you mean --video"),
                         (["run"] + common + ["--out", out_dir("bs"), "--box-scale", "0"], "--box-scale"),
                         (["run"] + common + ["--out", out_dir("bs"), "--backend", "gpu"], "--backend"),
                         (["batch", "--jobz", "2", "--out", out_dir("b")], "did you mean --jobs"), ([], "command"),
                         (["convert", "--checkpoint", boxes, "--out", out_dir("c"), "--vit-heads", "0"], "--vit-heads"),
                         (["bench", "--repeats", "0"], "--repeats")):
        r = run([haptic] + args)
        ok, why = one_error(r, needle, 2)
        check(ok and len(r.stderr) < 400, f"usage error {' '.join(args[:2])}: exit 2, one line: {why}")

    # 12. Interpolated frames are flagged in the npz and json; the gap rule is documented.
    gaps = json.loads(json.dumps(bj))
    for f in (5, 6, 7):
        gaps["tracks"][0]["boxes"][f] = None
    out = out_dir("gaps")
    r = run([haptic, "run", "--video", video, "--boxes", write("i15_gaps.json", gaps), "--weights", weights,
             "--out", out, "-q"] + fast)
    if r.returncode == 0:
        tid = gaps["tracks"][0]["id"]
        z = np.load(os.path.join(out, tid + ".npz"))
        js = json.load(open(os.path.join(out, tid + ".json")))
        want = [f in (5, 6, 7) for f in range(FRAMES)]
        check("interpolated" in z and z["interpolated"].tolist() == want,
              f"npz interpolated flags the filled frames ({z['interpolated'].astype(int).tolist() if 'interpolated' in z else None})")
        check([fr["interpolated"] for fr in js["frames"]] == want, "json frames carry interpolated")
    else:
        check(False, f"run with gaps: {r.stderr[-300:]}")
    doc = open(os.path.join(os.environ.get("HAPTIC_SOURCE", os.path.join(os.path.dirname(__file__), "..", "..")),
                            "docs", "outputs.md")).read()
    check("at least half" in doc and "interpolated" in doc, "docs/outputs.md documents the gap rule")

    # 13. Tiny boxes are warned about, with the size the network expects.
    tiny = json.loads(json.dumps(bj))
    b = tiny["tracks"][0]["boxes"][2]
    tiny["tracks"][0]["boxes"][2] = [b[0], b[1], b[0] + 5, b[1] + 5]
    r = run([haptic, "run", "--video", video, "--boxes", write("i15_tiny.json", tiny), "--weights", weights,
             "--out", out_dir("tiny")] + fast)
    warn = [l for l in r.stderr.splitlines() if "warning" in l and "32 px" in l]
    check(r.returncode == 0 and len(warn) == 1 and "256" in warn[0], f"a 5 px box is warned about: {warn}")


def big_video_case(haptic, tmp, video, boxes, weights, bj):
    """2. Videos: overlay.mp4 at a bounded size by default, progress for every stage, speeds."""
    if cv2 is None:
        return
    frames = []
    cap = cv2.VideoCapture(video)
    while True:
        ok, f = cap.read()
        if not ok:
            break
        frames.append(cv2.resize(f, (1600, 1200), interpolation=cv2.INTER_LINEAR))
    big = os.path.join(tmp, "i15_big.avi")
    wr = cv2.VideoWriter(big, cv2.VideoWriter_fourcc(*"MJPG"), 12, (1600, 1200))
    for f in frames:
        wr.write(f)
    wr.release()
    sx = 1600 / 320
    scaled = json.loads(json.dumps(bj))
    for t in scaled["tracks"]:
        t["boxes"] = [None if b is None else [v * sx for v in b] for b in t["boxes"]]
    k = scaled["intrinsics"]
    scaled["intrinsics"] = {"fx": k["fx"] * sx, "fy": k["fy"] * sx, "cx": (k["cx"] + 0.5) * sx - 0.5,
                            "cy": (k["cy"] + 0.5) * sx - 0.5}
    bp = os.path.join(tmp, "i15_big.json")
    json.dump(scaled, open(bp, "w"))
    out = os.path.join(tmp, "i15_bigout")
    r = run([haptic, "run", "--video", big, "--boxes", bp, "--weights", weights, "--out", out, "--backend", "cpu",
             "--box-smoothing", "none"])
    check(r.returncode == 0, f"a 1600x1200 run with videos ({r.stderr.strip()[-300:]})")
    if r.returncode != 0:
        return
    c = cv2.VideoCapture(os.path.join(out, "overlay.mp4"))
    size = (int(c.get(cv2.CAP_PROP_FRAME_WIDTH)), int(c.get(cv2.CAP_PROP_FRAME_HEIGHT)))
    check(size == (1280, 960), f"overlay.mp4 long side bounded at 1280 by default: {size}")
    check(video_frames(os.path.join(out, "overlay.mp4")) == FRAMES, "overlay.mp4 has every frame")
    check("network" in r.stderr and "writing videos" in r.stderr, "progress for the network and the video writing")
    last = [l for l in r.stderr.splitlines() if l.startswith("haptic run: ") and "end to end" in l]
    check(len(last) == 1 and "network" in last[0], f"end-to-end frames/s beside the network's: {last}")
    s = json.load(open(os.path.join(out, "summary.json")))
    check(s["frames_per_second"] > 0 and s["network_frames_per_second"] >= s["frames_per_second"] and
          s["seconds"]["total"] >= s["seconds"]["network"], f"summary speeds: {s['frames_per_second']:.2f} end to end, "
          f"{s['network_frames_per_second']:.2f} network, seconds {s['seconds']}")
    out0 = os.path.join(tmp, "i15_bigout0")
    r = run([haptic, "run", "--video", big, "--boxes", bp, "--weights", weights, "--out", out0, "--backend", "cpu",
             "--box-smoothing", "none", "--video-size", "0", "-q"])
    c = cv2.VideoCapture(os.path.join(out0, "overlay.mp4"))
    size = (int(c.get(cv2.CAP_PROP_FRAME_WIDTH)), int(c.get(cv2.CAP_PROP_FRAME_HEIGHT)))
    check(r.returncode == 0 and size == (1600, 1200), f"--video-size 0: the video's own size: {size}")
    # The streamed overlay (drawn while the network runs) and the same frame drawn after it at
    # full size, scaled: the meshes land in the same place (mean abs difference of the frames,
    # a few grey levels from the two scalings).
    a = cv2.VideoCapture(os.path.join(out, "overlay.mp4"))
    b = cv2.VideoCapture(os.path.join(out0, "overlay.mp4"))
    diffs = []
    for _ in range(FRAMES):
        ok1, fa = a.read()
        ok2, fb = b.read()
        if not (ok1 and ok2):
            break
        fb = cv2.resize(fb, (fa.shape[1], fa.shape[0]), interpolation=cv2.INTER_AREA)
        diffs.append(float(np.abs(fa.astype(np.float32) - fb.astype(np.float32)).mean()))
    check(len(diffs) == FRAMES and max(diffs) < 6, f"bounded and full-size overlays agree: {max(diffs or [99]):.2f}")


def precision_case(haptic, tmp, args):
    """--precision (and --f16, its alias) on `haptic run`: a precision the backend lacks is one
    error before anything runs; bf16 on the CPU path runs, is recorded in summary.json and moves
    the joints by about bf16's rounding; auto records its choice and why."""
    expect_refused("f16 on the cpu path", args() + ["--precision", "f16"], tmp, "the CPU path has no fp16")
    expect_refused("--f16 on the cpu path", args() + ["--f16"], tmp, "the CPU path has no fp16")
    expect_refused("--f16 with --precision", args() + ["--f16", "--precision", "bf16"], tmp, "--f16")
    expect_refused("unknown precision", args() + ["--precision", "fp8"], tmp, "fp8")
    summaries, joints = {}, {}
    for p in ("f32", "bf16", "auto"):
        out = os.path.join(tmp, "prec_" + p)
        r = run(args() + ["--precision", p, "--out", out])
        check(r.returncode == 0, f"--precision {p} --backend cpu runs ({r.stderr.strip()[-300:]})")
        if r.returncode != 0:
            return
        if p == "auto":
            check("haptic: precision " in r.stderr, f"auto prints its choice ({r.stderr.strip()[-300:]})")
        summaries[p] = json.load(open(os.path.join(out, "summary.json")))
        tracks = sorted(f for f in os.listdir(out) if f.endswith(".npz"))
        joints[p] = np.concatenate([np.load(os.path.join(out, t))["joints"].ravel() for t in tracks])
    for p in ("f32", "bf16"):
        s = summaries[p]
        check(s.get("precision") == p and ("--precision " + p) in s.get("precision_choice", ""),
              f"summary.json records --precision {p} ({s.get('precision')}, {s.get('precision_choice')})")
    a = summaries["auto"]
    check(a.get("precision") in ("f32", "bf16") and a.get("precision_choice", "").startswith("auto:"),
          f"summary.json records auto's choice and why ({a.get('precision')}, {a.get('precision_choice')})")
    # bf16 rounds each product's operands to 8 significant bits (2^-9 relative): the joints move,
    # by far less than a hand (the demo's random model: ~1 mm measured; 1 cm is the bar here).
    d = float(np.nanmax(np.abs(joints["bf16"] - joints["f32"])))
    print(f"  run --precision bf16 vs f32: joints max difference {d * 1000:.3f} mm")
    check(0 < d < 0.01, f"bf16 joints differ from f32 by 0 < {d:.2e} m < 1 cm")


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
        precision_case(haptic, tmp, args)
        issue15(haptic, tmp, video, boxes, weights, bj)
        big_video_case(haptic, tmp, video, boxes, weights, bj)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    print(f"{len(failures)} failed" if failures else "PASS")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
