"""The tracker's MediaPipe calculators in C++ (host/detect/, through $HAPTIC_BUILD/tools/detect_dump)
against the independent NumPy port in mediapipe_calculators.py, on the same raw model outputs:
random and structured palm outputs (2016x18 regressors + logits) and landmark outputs. Checks
the decoded detections, the NMS results, the letterbox removal, the palm ROIs, the projected
landmarks, the rotated world landmarks and the next ROIs.

Tolerance 1e-5 (absolute, on coordinates normalised to [0, 1] and on radians): the C++ computes
in float32 as MediaPipe does, the reference in float64. A float32 sum of at most a few dozen
weighted terms of size <= 2 and one trig call err by well under 1e-6; the margin covers the ROI
transforms' x2.6 scaling of those errors and the rotation of random palms whose keypoints 0 and 2
nearly coincide (atan2 of a difference of float32 pixels: seen up to 7e-6 rad). If tests/data/hands/palm_raw_*.npz exist (real palm
outputs recorded with tests/py/tflite_runner.py), they are compared too."""
import glob
import os
import subprocess
import sys
import tempfile

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import mediapipe_calculators as mp  # noqa: E402

SEED = int(os.environ.get("HAPTIC_SEED", "20261217"))
TOL = 1e-5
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
    path = os.path.join(build, "tools", "detect_dump")
    if not os.path.exists(path):
        print("FAIL: " + path + " not built")
        sys.exit(1)
    return path


def run_cpp(inputs):
    with tempfile.TemporaryDirectory() as d:
        src, dst = os.path.join(d, "in.npz"), os.path.join(d, "out.npz")
        np.savez(src, **inputs)
        r = subprocess.run([tool(), src, dst], capture_output=True, text=True)
        if r.returncode != 0:
            raise RuntimeError("detect_dump failed: " + r.stderr)
        with np.load(dst) as z:
            return {k: z[k] for k in z.files}


def angle_diff(a, b):
    return np.abs(mp.norm_rad(a - b))


def compare_rows(name, got, want, angle_cols=()):
    if got.shape != want.shape:
        check(name, False, "shape %s, reference %s" % (got.shape, want.shape))
        return
    if got.size == 0:
        check(name, True, "empty")
        return
    diff = np.abs(got.astype(np.float64) - want)
    for c in angle_cols:
        diff[:, c] = angle_diff(got[:, c].astype(np.float64), want[:, c])
    worst = float(diff.max())
    where = np.unravel_index(int(np.argmax(diff)), diff.shape)
    check(name, worst <= TOL, "%d rows, max |diff| %.2e (column %d, value %.4g)"
          % (len(got), worst, where[1], float(want[where])))


# ---- inputs ---------------------------------------------------------------------------------
rng = np.random.default_rng(SEED)
A = mp.anchors()
cases = []  # (regressors, logits, pad, (W, H))


def random_palm():
    reg = np.empty((2016, 18), np.float32)
    reg[:, :2] = rng.normal(0, 20, (2016, 2))
    reg[:, 2:4] = rng.uniform(-5, 60, (2016, 2))   # some negative sizes, dropped
    reg[:, 4:] = rng.normal(0, 30, (2016, 14))
    logits = rng.normal(-3, 3, 2016).astype(np.float32)
    return reg, logits


def structured_palm(n_hands):
    """Several hands, each seen by the anchors near it with jittered boxes: the clusters NMS
    merges, as real outputs look."""
    reg = rng.normal(0, 3, (2016, 18)).astype(np.float32)
    logits = rng.normal(-8, 1, 2016).astype(np.float32)
    for _ in range(n_hands):
        c = rng.uniform(30, 162, 2)
        size = rng.uniform(20, 50)
        angle = rng.uniform(-np.pi, np.pi)
        near = np.where(np.linalg.norm(A * 192 - c, axis=1) < 18)[0]
        for i in near:
            centre = c + rng.normal(0, 1.5, 2)
            reg[i, 0:2] = centre - A[i] * 192
            reg[i, 2:4] = size + rng.normal(0, 2, 2)
            for k in range(7):
                # keypoint k of a palm turned by `angle`: wrist below, fingers above
                off = np.array([0.25 * (k - 3), 0.4 - 0.15 * k]) * size
                rot = mp.rot2(angle) @ off
                reg[i, 4 + 2 * k:6 + 2 * k] = centre + rot + rng.normal(0, 1, 2) - A[i] * 192
            logits[i] = rng.normal(2.5, 1.5)
    logits[rng.integers(0, 2016, 3)] = 500.0   # clipped to 100
    return reg, logits


pads = [((0.0, 0.125, 0.0, 0.125), (640, 480)), ((0.21875, 0.0, 0.21875, 0.0), (480, 854)),
        ((0.0, 0.0, 0.0, 0.0), (300, 300)), ((0.0, 0.21875, 0.0, 0.21875), (1280, 720))]
for i in range(6):
    pad, size = pads[i % len(pads)]
    cases.append(random_palm() + (pad, size))
for i in range(8):
    pad, size = pads[i % len(pads)]
    cases.append(structured_palm(1 + i % 4) + (pad, size))

# Real palm outputs, when recorded (see the module docstring).
here = os.path.dirname(os.path.abspath(__file__))
for path in sorted(glob.glob(os.path.join(here, "..", "data", "hands", "palm_raw_*.npz"))):
    with np.load(path) as z:
        cases.append((z["regressors"].reshape(2016, 18).astype(np.float32),
                      z["logits"].reshape(2016).astype(np.float32),
                      tuple(float(v) for v in z["pad"]), tuple(int(v) for v in z["image_size"])))
        print("real palm outputs:", os.path.basename(path))

lm_cases = []  # (xyz, world, rect, pad, (W, H))
shape = np.zeros((21, 2))
shape[0] = (0, 0.45)
for j in range(1, 5):
    shape[j] = (-0.15 - 0.08 * j, 0.35 - 0.12 * j)
for f in range(4):
    for j in range(4):
        shape[5 + 4 * f + j] = (-0.25 + 0.17 * f, 0.05 - 0.12 * j)
for i in range(40):
    W, H = [(640, 480), (480, 854), (1280, 720), (300, 300)][i % 4]
    side_px = rng.uniform(60, 300)
    rect = np.array([rng.uniform(0.1, 0.9), rng.uniform(0.1, 0.9), side_px / W, side_px / H,
                     rng.uniform(-np.pi, np.pi)], np.float32)
    if i % 2 == 0:   # random points anywhere in the crop
        xyz = np.stack([rng.uniform(0, 224, 21), rng.uniform(0, 224, 21), rng.normal(0, 20, 21)], 1)
    else:            # a hand in a random pose
        pts = shape @ mp.rot2(rng.uniform(-1, 1)).T * rng.uniform(100, 200) + 112
        xyz = np.concatenate([pts + rng.normal(0, 3, (21, 2)), rng.normal(0, 10, (21, 1))], 1)
    pad = (0.0, 0.0, 0.0, 0.0) if i % 5 else (0.1, 0.0, 0.1, 0.0)
    world = rng.normal(0, 0.05, (21, 3))
    lm_cases.append((xyz.astype(np.float32).ravel(), world.astype(np.float32).ravel(), rect, pad, (W, H)))



# ---- real model outputs ---------------------------------------------------------------------
def warp(rgb, rect_px, size, replicate):
    """ImageToTensor as MediaPipe does it on the CPU (keep_aspect_ratio, boxPoints ->
    warpPerspective INTER_LINEAR on the 8-bit image, then /255); returns the tensor and the
    letterbox [l, t, r, b]."""
    import cv2
    cx, cy, w, h, rot = rect_px
    if h / w < 1:
        pad, h = (0.0, (1 - h / w) / 2, 0.0, (1 - h / w) / 2), w
    else:
        pad, w = ((1 - w / h) / 2, 0.0, (1 - w / h) / 2, 0.0), h
    src = cv2.boxPoints(((cx, cy), (w, h), rot * 180 / np.pi)).astype(np.float32)
    dst = np.array([[0, size], [0, 0], [size, 0], [size, size]], np.float32)
    m = cv2.getPerspectiveTransform(src, dst)
    out = cv2.warpPerspective(rgb, m, (size, size), flags=cv2.INTER_LINEAR,
                              borderMode=cv2.BORDER_REPLICATE if replicate else cv2.BORDER_CONSTANT)
    return out.astype(np.float32) / np.float32(255), pad


def real_model_cases():
    """Raw outputs of the real models (run by the independent tfjs-tflite runner of
    tests/py/tflite_runner.py) on the photos in tests/data/hands/, or on two synthetic frames
    when there are none: palm outputs as they are and with the logits shifted so that the 40 best
    anchors pass (real box geometry for NMS even where nothing is a hand), and landmark outputs on
    crops at the reference's palm ROIs or at a rotated centre square."""
    try:
        import tflite_runner
    except ImportError:
        print("note: tests/py/tflite_runner.py absent: no real model outputs compared")
        return [], []
    ok, why = tflite_runner.available()
    if not ok:
        print("note: the tfjs-tflite runner is not installed (" + why + "): no real model outputs")
        return [], []
    models = os.environ.get("HAPTIC_MODELS") or os.path.expanduser("~/.cache/haptic-vk/models")
    palm_model = os.path.join(models, "palm_detection_full.tflite")
    lm_model = os.path.join(models, "hand_landmark_full.tflite")
    if not (os.path.exists(palm_model) and os.path.exists(lm_model)):
        print("note: no models in " + models + " (haptic models fetch): no real model outputs")
        return [], []
    import cv2
    photos = sorted(glob.glob(os.path.join(here, "..", "data", "hands", "*.jpg")) +
                    glob.glob(os.path.join(here, "..", "data", "hands", "*.png")))
    images = [cv2.cvtColor(cv2.imread(p), cv2.COLOR_BGR2RGB) for p in photos]
    if not images:
        g = np.random.default_rng(SEED + 1)
        yy, xx = np.mgrid[0:360, 0:480]
        for k in range(2):
            base = np.stack([xx * 0.4 + 40 * k, yy * 0.5, (xx + yy) * 0.2], 2) + g.normal(0, 20, (360, 480, 3))
            images.append(np.clip(base, 0, 255).astype(np.uint8))
    print("real model outputs on %d %s" % (len(images), "photos" if photos else "synthetic frames"))
    palm_in, pads = [], []
    for im in images:
        H, W = im.shape[:2]
        x, pad = warp(im, (W / 2, H / 2, W, H, 0.0), 192, False)
        palm_in.append(x)
        pads.append(pad)
    po = tflite_runner.run(palm_model, np.stack(palm_in))
    palm_cases, crops, crop_rects, sizes = [], [], [], []
    for i, im in enumerate(images):
        H, W = im.shape[:2]
        reg = po["Identity"][i].reshape(2016, 18).astype(np.float32)
        logits = po["Identity_1"][i].reshape(2016).astype(np.float32)
        palm_cases.append((reg, logits, pads[i], (W, H)))
        shifted = (logits - np.sort(logits)[-40] + 1e-3).astype(np.float32)
        palm_cases.append((reg, shifted, pads[i], (W, H)))
        dets = mp.unletterbox_detections(mp.weighted_nms(mp.decode(reg, logits)), pads[i])
        rects = [mp.palm_rect(d, W, H) for d in dets[:2]]
        if not rects:
            side = 0.5 * min(W, H)
            rects = [np.array([0.5, 0.5, side / W, side / H, 0.4])]
        for r in rects:
            x, _ = warp(im, (r[0] * W, r[1] * H, r[2] * W, r[3] * H, r[4]), 224, True)
            crops.append(x)
            crop_rects.append(np.asarray(r, np.float32))
            sizes.append((W, H))
    lo = tflite_runner.run(lm_model, np.stack(crops))
    lm = []
    for j in range(len(crops)):
        lm.append((lo["Identity"][j].reshape(63).astype(np.float32),
                   lo["Identity_3"][j].reshape(63).astype(np.float32), crop_rects[j],
                   (0.0, 0.0, 0.0, 0.0), sizes[j]))
    return palm_cases, lm


real_palm, real_lm = real_model_cases()
n_real_palm, n_real_lm = len(real_palm), len(real_lm)
cases += real_palm
lm_cases += real_lm

inputs = {
    "palm_regressors": np.stack([c[0] for c in cases]),
    "palm_logits": np.stack([c[1] for c in cases]),
    "palm_pad": np.array([c[2] for c in cases], np.float32),
    "palm_image": np.array([c[3] for c in cases], np.int64),
    "lm_xyz": np.stack([c[0] for c in lm_cases]),
    "lm_world": np.stack([c[1] for c in lm_cases]),
    "lm_rect": np.stack([c[2] for c in lm_cases]),
    "lm_pad": np.array([c[3] for c in lm_cases], np.float32),
    "lm_image": np.array([c[4] for c in lm_cases], np.int64),
}
out = run_cpp(inputs)

# ---- palm -----------------------------------------------------------------------------------
ref = {"decoded": [], "nms": [], "palm_dets": [], "palm_rects": []}
for c, (reg, logits, pad, (W, H)) in enumerate(cases):
    # the reference sees the float32 inputs the C++ sees
    d = mp.decode(reg, logits)
    n = mp.weighted_nms(d)
    u = mp.unletterbox_detections(n, pad)
    tag = np.full((len(d), 1), c)
    ref["decoded"].append(np.concatenate([np.full((len(d), 1), c), d], 1))
    ref["nms"].append(np.concatenate([np.full((len(n), 1), c), n], 1))
    ref["palm_dets"].append(np.concatenate([np.full((len(u), 1), c), u], 1))
    rects = [np.concatenate([[c], mp.palm_rect(x, W, H)]) for x in u]
    ref["palm_rects"].append(np.array(rects).reshape(-1, 6))
ref = {k: np.concatenate(v, 0) for k, v in ref.items()}
n_dec = len(ref["decoded"])
n_nms = len(ref["nms"])
check("palm cases have detections to compare", n_dec > 200 and n_nms > 20,
      "%d decoded, %d after NMS over %d cases" % (n_dec, n_nms, len(cases)))
check("NMS merged clusters", n_nms < n_dec)
compare_rows("decoded detections", out["decoded"], ref["decoded"])
compare_rows("weighted NMS", out["nms"], ref["nms"])
compare_rows("letterbox removal", out["palm_dets"], ref["palm_dets"])
compare_rows("palm ROIs", out["palm_rects"], ref["palm_rects"], angle_cols=(5,))

# ---- landmarks ------------------------------------------------------------------------------
norm_ref, world_ref, next_ref = [], [], []
for xyz, world, rect, pad, (W, H) in lm_cases:
    nrm, wld = mp.project(xyz, world, rect.astype(np.float64), pad)
    norm_ref.append(nrm.ravel())
    world_ref.append(wld.ravel())
    next_ref.append(mp.landmark_rect(nrm, W, H))
compare_rows("projected landmarks", out["lm_norm"], np.array(norm_ref))
compare_rows("world landmarks", out["lm_world_out"], np.array(world_ref))
compare_rows("next ROIs", out["lm_next"], np.array(next_ref), angle_cols=(4,))

if FAILURES:
    print("FAILED:", ", ".join(FAILURES))
    sys.exit(1)
print("all ok")
