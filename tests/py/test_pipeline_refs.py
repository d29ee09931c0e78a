"""The CPU stages of `haptic run` (gap filling, the official box smoothing, windows, crops,
trajectory math) against the Python references of ref_pipeline.py, on seeded random inputs.
Drives $HAPTIC_BUILD/tools/pipeline_dump, which runs the C++ stages on an npz of inputs."""
import os
import subprocess
import sys
import tempfile

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import ref_pipeline as ref  # noqa: E402

f32 = np.float32
SEED = int(os.environ.get("HAPTIC_SEED", "20240605"))
FAILURES = []


def check(name, ok, detail=""):
    print(("ok   " if ok else "FAIL ") + name + (": " + detail if detail else ""))
    if not ok:
        FAILURES.append(name)


def tool():
    build = os.environ.get("HAPTIC_BUILD")
    if not build:
        print("SKIP: HAPTIC_BUILD not set (run through ctest)")
        sys.exit(77)
    path = os.path.join(build, "tools", "pipeline_dump")
    if not os.path.exists(path):
        print("FAIL: %s not built" % path)
        sys.exit(1)
    return path


def run_dump(inputs):
    with tempfile.TemporaryDirectory() as d:
        src, dst = os.path.join(d, "in.npz"), os.path.join(d, "out.npz")
        np.savez(src, **inputs)
        r = subprocess.run([tool(), src, dst], capture_output=True, text=True)
        if r.returncode != 0:
            raise RuntimeError("pipeline_dump failed: " + r.stderr)
        with np.load(dst) as z:
            return {k: z[k] for k in z.files}


def ulps(a, b):
    """Largest distance in float32 units in the last place."""
    a = np.asarray(a, f32).ravel().view(np.int32).astype(np.int64)
    b = np.asarray(b, f32).ravel().view(np.int32).astype(np.int64)
    a = np.where(a < 0, -(a & 0x7FFFFFFF), a)
    b = np.where(b < 0, -(b & 0x7FFFFFFF), b)
    return int(np.max(np.abs(a - b))) if a.size else 0


def random_track(rng, n, missing):
    """A hand moving smoothly with jitter, like a detector's boxes, with a fraction missing."""
    t = np.arange(n)
    cx = 300 + 80 * np.sin(t / 7.0 + rng.uniform(0, 6)) + rng.normal(0, 3, n)
    cy = 200 + 50 * np.cos(t / 9.0 + rng.uniform(0, 6)) + rng.normal(0, 3, n)
    w = rng.uniform(40, 160) * (1 + 0.2 * np.sin(t / 11.0)) + rng.normal(0, 2, n)
    h = w * rng.uniform(0.8, 1.25) + rng.normal(0, 2, n)
    boxes = np.stack([cx - w / 2, cy - h / 2, cx + w / 2, cy + h / 2], 1).astype(f32)
    has = rng.uniform(size=n) >= missing
    return boxes, has


def test_boxes(rng):
    cases = [(1, 0.0), (2, 0.0), (3, 0.3), (5, 0.3), (9, 0.4), (17, 0.3), (40, 0.45), (123, 0.3),
             (30, 0.9)]
    worst = {"smooth_c": 0.0, "smooth_s": 0.0, "sides": 0.0}
    worst_ulps = {"smooth_c": 0, "smooth_s": 0, "sides": 0}
    identical = total = 0
    for n, missing in cases:
        boxes, has = random_track(rng, n, missing)
        if n >= 3 and missing < 0.5:
            has[0] = False  # a gap before the first box
            has[-1] = False
            has[n // 2] = True
        k = f32(rng.choice([1.0, 2.0 / 3.0]))
        out = run_dump({"boxes": boxes, "has_box": has, "box_scale": k})
        expect = ref.fill_gaps(boxes, has)
        name = "boxes n=%d" % n
        check(name + " skip decision", bool(out["skipped"]) == (expect is None))
        if expect is None:
            continue
        filled, valid = expect
        check(name + " gap filling", np.array_equal(out["filled"], filled) and
              np.array_equal(out["valid"], valid), "max diff %.3g" % np.abs(out["filled"] - filled).max())
        c, s = ref.centre_scale(filled)
        check(name + " centre/scale", np.array_equal(out["centre"], c) and np.array_equal(out["scale"], s))
        cs, ss = ref.smooth_official(c, s)
        sides = ref.crop_sides(ss, k)
        for key, a, b in (("smooth_c", out["centre_smooth"], cs), ("smooth_s", out["scale_smooth"], ss),
                          ("sides", out["sides"], sides)):
            worst[key] = max(worst[key], float(np.abs(a - b).max()))
            worst_ulps[key] = max(worst_ulps[key], ulps(a, b))
            identical += int(np.sum(a == b))
            total += a.size
        check(name + " smoothing moved the boxes", n < 3 or float(np.abs(cs - c).max()) > 1e-4)
        check(name + " sides without smoothing", np.array_equal(out["sides_none"], ref.crop_sides(s, k)))
    # "Reproduced to float32 rounding": the C++ side models the rounding of torch's AVX2 CPU
    # kernels (which ops fuse into FMA, the order of the norm's sum), so against that build it
    # agrees bit for bit; one differing rounding grows to thousands of ulps over 1000 steps.
    # Another kernel build (no AVX2, a newer torch) rounds differently: there the check is
    # that the smoothing agrees to what float32 chaos allows.
    import torch
    avx2 = "CPU capability usage: AVX2" in torch.__config__.show()
    limit = 4 if avx2 else 1 << 16
    if not avx2:
        print("note: torch does not use its AVX2 kernels here: smoothing compared loosely")
    print("smoothing vs torch.optim.AdamW: max |diff| centre %.3g px, scale %.3g, sides %.3g px; "
          "max ulps %s; %d of %d values bit-identical" % (worst["smooth_c"], worst["smooth_s"],
                                                          worst["sides"], worst_ulps, identical, total))
    check("smoothing within %d ulps of torch" % limit, max(worst_ulps.values()) <= limit, str(worst_ulps))
    check("smoothing within 1e-3 px / 1e-5 of torch", worst["smooth_c"] <= 1e-3 and worst["smooth_s"] <= 1e-5)


def test_windows(rng):
    ok = True
    for T in (1, 2, 3, 8):
        for n in list(range(1, 26)) + [57, 100]:
            sides = rng.uniform(50, 400, n).astype(f32)
            out = run_dump({"n_frames": np.int64(n), "window_T": np.int64(T), "win_sides": sides})
            w = ref.make_windows(n, T)
            wb = ref.write_back(w, n)
            bs = np.array([ref.window_box_size(sides, x) for x in w], f32)
            good = (np.array_equal(out["windows"], np.array(w)) and np.array_equal(out["write_back"], wb)
                    and np.array_equal(out["window_box_size"], bs))
            if not good:
                print("  windows differ for n=%d T=%d" % (n, T))
            ok = ok and good
    check("windows, write-back and window box sizes (T in 1,2,3,8; n in 1..25, 57, 100)", ok)
    # The SPEC's own example of the rule: with T = 8, 10 frames give windows 0..7 and 7..13
    # padded with frame 9; frame 7 keeps window 0's result, frame 9 the last padded slot.
    w = ref.make_windows(10, 8)
    wb = ref.write_back(w, 10)
    check("write-back rule example", w == [list(range(8)), [7, 8, 9, 9, 9, 9, 9, 9]]
          and tuple(wb[7]) == (0, 7) and tuple(wb[9]) == (1, 7))


def test_crops(rng):
    try:
        import cv2  # noqa: F401
    except ImportError:
        print("note: python3-opencv is not installed: crop comparison not run")
        return
    worst_tensor = 0.0
    for H, W in ((97, 143), (120, 80), (64, 64)):
        yy, xx = np.mgrid[0:H, 0:W]
        img = np.stack([128 + 100 * np.sin(xx / 5.0 + c) * np.cos(yy / 7.0 - c) for c in range(3)], -1)
        img = np.clip(img + rng.normal(0, 20, img.shape), 0, 255).astype(np.uint8)
        M = 6
        centre = np.stack([rng.uniform(-10, W + 10, M), rng.uniform(-10, H + 10, M)], 1).astype(f32)
        side = rng.uniform(8, 2.5 * max(W, H), M).astype(f32)
        left = np.array([False, True] * (M // 2))
        out = run_dump({"image": img, "crop_centre": centre, "crop_side": side, "crop_left": left})
        for i in range(M):
            p = ref.crop_patch(img, centre[i, 0], centre[i, 1], side[i], bool(left[i]))
            t = ref.normalise(p)
            same = np.array_equal(out["crop_patch"][i], p)
            worst_tensor = max(worst_tensor, float(np.abs(out["crop_tensor"][i] - t).max()))
            check("crop %dx%d #%d (%s) uint8 patch identical" % (W, H, i, "left" if left[i] else "right"),
                  same, "" if same else "%d values differ" % int(np.sum(out["crop_patch"][i] != p)))
        for l in (0, 1):
            p = ref.full_frame_patch(img, bool(l))
            worst_tensor = max(worst_tensor, float(np.abs(out["full_tensor"][l] - ref.normalise(p)).max()))
            check("full frame %dx%d %s identical" % (W, H, "left" if l else "right"),
                  np.array_equal(out["full_patch"][l], p))
    print("crops vs OpenCV-Python: max |diff| of the normalised tensors %.3g" % worst_tensor)
    check("normalised tensors agree to float rounding", worst_tensor <= 1e-6)


def test_uplift(rng):
    worst = 0.0
    for left in (False, True):
        for custom in (False, True):
            K, T, P = 4, 8, 21
            W, H = (640, 480) if not custom else (1280, 720)
            s = rng.uniform(0.6, 1.4, (K, T))
            cam = np.stack([s, rng.normal(0, 0.05, (K, T)), rng.normal(0, 0.05, (K, T))], -1).astype(f32)
            depth = (np.cumsum(rng.normal(0, 0.02, (K, T)), 1) + rng.uniform(-3, 3, (K, 1))).astype(f32)
            centre = np.stack([rng.uniform(0, W, (K, T)), rng.uniform(0, H, (K, T))], -1).astype(f32)
            box = rng.uniform(60, 300, K).astype(f32)
            pts = rng.normal(0, 0.05, (K, T, P, 3)).astype(f32)
            intr = np.array([1000, 990, 610, 380], f32) if custom else ref.default_intrinsics(W, H)
            inputs = {"pred_cam": cam, "pred_depth": depth, "slot_centre": centre, "box_size": box,
                      "width": np.int64(W), "height": np.int64(H), "left": np.bool_(left), "points": pts}
            if custom:
                inputs["intrinsics"] = intr
            out = run_dump(inputs)
            tag = "%s, %s intrinsics" % ("left" if left else "right", "given" if custom else "default")
            check("default intrinsics " + tag, np.array_equal(out["default_intrinsics"], ref.default_intrinsics(W, H)))
            for mode in ("haptic", "weak2full"):
                t = ref.uplift(cam, depth, centre, box, W, H, intr, left, mode)
                cp = np.stack([[ref.to_camera(pts[k, j], t[k, j], left) for j in range(T)] for k in range(K)])
                uv = ref.project(cp, intr)
                for key, a, b in (("transl", out["transl_" + mode], t), ("cam_points", out["cam_points_" + mode], cp),
                                  ("uv", out["uv_" + mode], uv)):
                    rel = float(np.max(np.abs(a - b) / np.maximum(np.abs(b), 1.0)))
                    worst = max(worst, rel)
                    check("%s %s %s" % (mode, key, tag), rel <= 1e-6, "max rel diff %.3g" % rel)
                if mode == "haptic":
                    # The chain: each window starts where the previous one ended.
                    chained = all(t[k + 1, 0, 2] == t[k, T - 1, 2] for k in range(K - 1))
                    check("depth chain continuous " + tag, chained)
    print("trajectory math vs reference: max relative diff %.3g" % worst)


def main():
    rng = np.random.default_rng(SEED)
    print("seed %d (rerun with HAPTIC_SEED=%d)" % (SEED, SEED))
    test_windows(rng)
    test_uplift(rng)
    test_crops(rng)
    test_boxes(rng)
    if FAILURES:
        print("%d checks failed: %s" % (len(FAILURES), ", ".join(FAILURES)))
        sys.exit(1)
    print("all checks passed")


if __name__ == "__main__":
    main()
