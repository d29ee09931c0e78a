"""Golden outputs of the four MediaPipe Hands models from the independent runner (tfjs-tflite,
tests/py/tflite_runner.py), on inputs built from the real photos and video in tests/data/hands/
and on a few synthetic patterns. The engine's tests compare against these at test time; nothing
generated here is committed.

    import detector_goldens as dg
    g = dg.goldens("palm_detection_full")     # dict of float32 arrays + "labels" (list of str)
    g["input"]      [N,192,192,3]  the exact tensors the runner was given
    g["Identity"]   [N,2016,18]    g["Identity_1"] [N,2016,1]     (palm)
    g["Identity"]   [N,63] ... g["Identity_3"] [N,63]             (landmark)
    g["letterbox"]  [N,4]  (palm) l,t,r,b padding fractions, 0 for synthetic rows
    g["roi"]        [N,5]  (landmark) cx,cy,w,h (pixels of the source image), rotation (rad);
                           NaN for synthetic rows
    dg.save(out_dir)  # out_dir/<model>.npz: the float32 arrays above + "labels_json" (a 0-d
                      # string, JSON list), readable by model/io/npz (read_npz,
                      # read_npz_strings); out_dir/<model>.json: labels, per-run ms, shapes

    python3 tests/py/detector_goldens.py --out DIR [--models DIR] [--model NAME ...]

Inputs, per DETECTOR.md §3 (image_to_tensor_calculator):
- palm: the whole RGB image letterboxed to 192x192 (keep_aspect_ratio), values /255,
  BORDER_ZERO, bilinear;
- landmark: a 224x224 rotated crop, BORDER_REPLICATE, around each hand that palm_detection_full
  finds in the photo: its best anchors (score >= 0.5, greedy IoU <= 0.3, at most 2 per image),
  decoded as tensors_to_detections does, letterbox removed, then MediaPipe's palm -> ROI rule
  (rotation from keypoints 0 -> 2, scale 2.6, shift_y -0.5, square long side). This is a hard
  NMS, not MediaPipe's weighted one: it only has to put a realistic hand crop in front of the
  landmark model; the tracker's own post-processing is tested elsewhere.
- synthetic (both kinds): constant 0.5, a ramp over x/y/channel, uniform random in [0,1)
  (seed 14), and all zeros.

Models come from $HAPTIC_MODELS or ~/.cache/haptic-vk/models (haptic models fetch), checked
by SHA-256. A missing model or runner fails in CI (CI=true) and skips (exit 77) elsewhere.
"""
import hashlib
import json
import math
import os
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import tflite_runner  # noqa: E402

try:
    import cv2
except ImportError:  # python3-opencv (tools/packages.txt)
    cv2 = None

SOURCE = Path(__file__).resolve().parents[2]
DATA = SOURCE / "tests" / "data" / "hands"

MODELS = ["palm_detection_full", "palm_detection_lite", "hand_landmark_full", "hand_landmark_lite"]
INPUT_SIZE = {"palm_detection_full": 192, "palm_detection_lite": 192,
              "hand_landmark_full": 224, "hand_landmark_lite": 224}
# name -> (bytes, SHA-256): a copy of model/io/detector_models.cpp's (test_detector_models checks
# that the two agree), so that these tests check the files independently of the program.
MODEL_FILES = {
    "palm_detection_full": (2341280, "2f25e740121983f68ffc05f99991d524dc0ea812134f6316a26125816941ee85"),
    "palm_detection_lite": (1985440, "e9a4aaddf90dda56a87235303cf00e4c2d3fb28725f68fd88772997dac905c18"),
    "hand_landmark_full": (5478688, "8c026882c9ec059ce0f8e75266bee5a9a23c341a40e0000df755374d3d1b9b68"),
    "hand_landmark_lite": (2071408, "d7fde8ac11f8ce03f8663775bfc323f4fc9f2a38062b4f4efa142874ef5b2a48"),
}

# The real sources: photos, and frames of the real video (tests/data/hands/README.md).
PHOTOS = ["hands.jpg", "three_people.jpg", "four.jpg", "two_hands_dislike.jpg", "two_hands_call.jpg"]
VIDEO = "asl_hand.mp4"
VIDEO_FRAMES = [0, 45, 90]

# palm_detection_cpu.pbtxt / ssd_anchors_calculator / tensors_to_detections_calculator
PALM_SIZE, LM_SIZE = 192, 224
SCORE_CLIP, MIN_SCORE, HARD_NMS_IOU, MAX_HANDS = 100.0, 0.5, 0.3, 2
# palm_detection_detection_to_roi.pbtxt
ROI_SCALE, ROI_SHIFT_Y = 2.6, -0.5
SEED = 14


# ---- models ---------------------------------------------------------------------------------
def models_dir(override=""):
    if override:
        return Path(override)
    if os.environ.get("HAPTIC_MODELS"):
        return Path(os.environ["HAPTIC_MODELS"])
    cache = Path(os.environ["XDG_CACHE_HOME"]) if os.environ.get("XDG_CACHE_HOME") \
        else Path.home() / ".cache"
    return cache / "haptic-vk" / "models"


def model_path(name, override=""):
    """Path of model `name` (e.g. "palm_detection_full"), size and SHA-256 checked; a missing or
    wrong file follows tflite_runner's policy (CI: RunnerMissing raised; else SKIP, exit 77)."""
    name = name[:-len(".tflite")] if name.endswith(".tflite") else name
    if name not in MODEL_FILES:
        raise ValueError(f"unknown detector model '{name}' (one of {', '.join(MODEL_FILES)})")
    p = models_dir(override) / (name + ".tflite")
    size, sha = MODEL_FILES[name]
    fetch = "haptic models fetch" + (f" --detector-models {override}" if override else "")
    if not p.is_file():
        tflite_runner.missing(f"{p}: detector model missing (run {fetch})")
    elif p.stat().st_size != size or hashlib.sha256(p.read_bytes()).hexdigest() != sha:
        tflite_runner.missing(f"{p}: not the published file ({size} bytes, SHA-256 {sha}); "
                              f"run {fetch}")
    return p


# ---- image to tensor (DETECTOR.md §3) -------------------------------------------------------
def load_rgb(path):
    bgr = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if bgr is None:
        raise FileNotFoundError(f"{path}: cannot read the image")
    return cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)


def video_frames(path, indices):
    cap = cv2.VideoCapture(str(path))
    want, out, i = set(indices), {}, 0
    while len(out) < len(want):
        ok, bgr = cap.read()
        if not ok:
            raise ValueError(f"{path}: has {i} frames, frames {sorted(want)} were asked for")
        if i in want:
            out[i] = cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)
        i += 1
    return [out[i] for i in indices]


def image_to_tensor(rgb, rect, size, border_zero):
    """rect = (cx, cy, w, h, rotation) in pixels. The ROI is padded to a square
    (keep_aspect_ratio), then output pixel (u, v) samples the image at
    c + R(rot) [(u/S - 0.5) w, (v/S - 0.5) h], bilinear, as MediaPipe's OpenCV converter's
    warpPerspective does. Returns (float32 [S,S,3] in [0,1], letterbox (l, t, r, b))."""
    cx, cy, w, h, rot = rect
    pad_x = pad_y = 0.0
    if h < w:
        pad_y = (1.0 - h / w) / 2.0
        h = w
    else:
        pad_x = (1.0 - w / h) / 2.0
        w = h
    c, s = math.cos(rot), math.sin(rot)
    # (u, v, 1) -> source (x, y): the inverse map, given to OpenCV as such.
    m = np.array([[c * w / size, -s * h / size, cx - 0.5 * (c * w - s * h)],
                  [s * w / size, c * h / size, cy - 0.5 * (s * w + c * h)],
                  [0.0, 0.0, 1.0]])
    out = cv2.warpPerspective(rgb, m, (size, size), flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP,
                              borderMode=cv2.BORDER_CONSTANT if border_zero else cv2.BORDER_REPLICATE,
                              borderValue=0)
    return out.astype(np.float32) / 255.0, (pad_x, pad_y, pad_x, pad_y)


def landmarks_to_image(landmarks, roi):
    """Landmark model output [63] (x, y, z in 224-px crop units) -> [21,3] image pixels, for a
    crop made by image_to_tensor(rgb, roi, 224, ...): the inverse of its map (z scaled like x)."""
    cx, cy, w, h, rot = roi
    p = np.asarray(landmarks, np.float64).reshape(21, 3)
    u, v = p[:, 0] / LM_SIZE - 0.5, p[:, 1] / LM_SIZE - 0.5
    c, s = math.cos(rot), math.sin(rot)
    return np.stack([cx + c * u * w - s * v * h, cy + s * u * w + c * v * h,
                     p[:, 2] / LM_SIZE * w], -1)


def palm_input(rgb):
    h, w = rgb.shape[:2]
    return image_to_tensor(rgb, (w / 2.0, h / 2.0, float(w), float(h), 0.0), PALM_SIZE, True)


# ---- palm detections -> landmark ROIs -------------------------------------------------------
def palm_anchors():
    """ssd_anchors_calculator with the palm options: stride 8 -> 24x24 cells x 2 anchors, then
    strides 16,16,16 merged -> 12x12 cells x 6; centres at cell centres, size fixed to 1."""
    rows = []
    for stride, per_cell in ((8, 2), (16, 6)):
        n = PALM_SIZE // stride
        for y in range(n):
            for x in range(n):
                rows += [((x + 0.5) / n, (y + 0.5) / n)] * per_cell
    return np.array(rows, np.float64)


def _iou(a, b):
    """Axis-aligned IoU of (xmin, ymin, xmax, ymax) boxes."""
    ix = max(0.0, min(a[2], b[2]) - max(a[0], b[0]))
    iy = max(0.0, min(a[3], b[3]) - max(a[1], b[1]))
    inter = ix * iy
    union = (a[2] - a[0]) * (a[3] - a[1]) + (b[2] - b[0]) * (b[3] - b[1]) - inter
    return inter / union if union > 0 else 0.0


def palm_rois(regressors, logits, letterbox, width, height):
    """Up to MAX_HANDS hand ROIs (cx, cy, w, h, rot in pixels) from one palm output
    ([2016,18], [2016,1]) on a letterboxed image of width x height."""
    anchors = palm_anchors()
    r = regressors.astype(np.float64)
    scores = 1.0 / (1.0 + np.exp(-np.clip(logits[:, 0].astype(np.float64), -SCORE_CLIP, SCORE_CLIP)))
    l, t, rr, b = letterbox
    picked = []
    for i in np.argsort(-scores, kind="stable"):
        if scores[i] < MIN_SCORE or len(picked) == MAX_HANDS:
            break
        xc, yc = r[i, 0] / PALM_SIZE + anchors[i, 0], r[i, 1] / PALM_SIZE + anchors[i, 1]
        w, h = r[i, 2] / PALM_SIZE, r[i, 3] / PALM_SIZE
        if not (w > 0 and h > 0):
            continue
        box = (xc - w / 2, yc - h / 2, xc + w / 2, yc + h / 2)
        if any(_iou(box, p[0]) > HARD_NMS_IOU for p in picked):
            continue
        kp = r[i, 4:18].reshape(7, 2) / PALM_SIZE + anchors[i]
        picked.append((box, kp, float(scores[i])))
    rois = []
    for box, kp, score in picked:
        # detection_letterbox_removal: back to fractions of the original image
        sx, sy = 1.0 - l - rr, 1.0 - t - b
        x0, y0, x1, y1 = (box[0] - l) / sx, (box[1] - t) / sy, (box[2] - l) / sx, (box[3] - t) / sy
        kx, ky = (kp[:, 0] - l) / sx, (kp[:, 1] - t) / sy
        # detections_to_rects: rotation from wrist centre (kp 0) to middle-finger MCP (kp 2), px
        ang = math.pi / 2 - math.atan2(-(ky[2] - ky[0]) * height, (kx[2] - kx[0]) * width)
        rot = ang - 2 * math.pi * math.floor((ang + math.pi) / (2 * math.pi))
        cx, cy, w, h = (x0 + x1) / 2, (y0 + y1) / 2, x1 - x0, y1 - y0
        # rect_transformation: shift along the rotated y axis, square the long side, scale
        cx += -height * h * ROI_SHIFT_Y * math.sin(rot) / width
        cy += height * h * ROI_SHIFT_Y * math.cos(rot) / height
        side = max(w * width, h * height) * ROI_SCALE
        rois.append(((cx * width, cy * height, side, side, rot), score))
    return rois


# ---- inputs ---------------------------------------------------------------------------------
def synthetic(size):
    """(labels, [4,S,S,3]) constant, ramp, random (seed SEED), zeros."""
    yy, xx = np.meshgrid(np.arange(size), np.arange(size), indexing="ij")
    ramp = np.stack([xx / (size - 1), yy / (size - 1), (xx + yy) / (2 * (size - 1))], -1)
    rnd = np.random.default_rng(SEED).random((size, size, 3))
    x = np.stack([np.full((size, size, 3), 0.5), ramp, rnd, np.zeros((size, size, 3))])
    return ["synthetic:constant_0.5", "synthetic:ramp", f"synthetic:random_seed{SEED}",
            "synthetic:zeros"], x.astype(np.float32)


def real_images():
    """[(label, RGB uint8)] for every photo and the chosen video frames."""
    if cv2 is None:
        raise RuntimeError("python3-opencv is needed to read tests/data/hands")
    out = [(f"photo:{p}", load_rgb(DATA / p)) for p in PHOTOS]
    for i, rgb in zip(VIDEO_FRAMES, video_frames(DATA / VIDEO, VIDEO_FRAMES)):
        out.append((f"video:{VIDEO}#{i}", rgb))
    return out


def palm_inputs():
    labels, xs, pads = [], [], []
    for label, rgb in real_images():
        x, pad = palm_input(rgb)
        labels.append(label)
        xs.append(x)
        pads.append(pad)
    syn_labels, syn = synthetic(PALM_SIZE)
    return (labels + syn_labels, np.concatenate([np.stack(xs), syn]),
            np.array(pads + [(0, 0, 0, 0)] * len(syn), np.float32))


# ---- goldens --------------------------------------------------------------------------------
_cache = {}


def goldens(name, models=""):
    """The golden record of model `name` (see the module doc). Memoised per process."""
    key = (name, str(models_dir(models)))
    if key in _cache:
        return _cache[key]
    if name.startswith("palm"):
        labels, x, pads = palm_inputs()
        out, info = tflite_runner.run_timed(model_path(name, models), x)
        g = dict(out, input=x, letterbox=pads)
    else:
        palm = goldens("palm_detection_full", models)
        labels, crops, rois = [], [], []
        for k, (label, rgb) in enumerate(real_images()):
            h, w = rgb.shape[:2]
            for j, (roi, score) in enumerate(palm_rois(palm["Identity"][k], palm["Identity_1"][k],
                                                       palm["letterbox"][k], w, h)):
                crop, _ = image_to_tensor(rgb, roi, LM_SIZE, False)
                labels.append(f"{label}:hand{j}:palm_score={score:.3f}")
                crops.append(crop)
                rois.append(roi)
        syn_labels, syn = synthetic(LM_SIZE)
        labels += syn_labels
        x = np.concatenate([np.stack(crops), syn]) if crops else syn
        rois = np.array(rois + [(np.nan,) * 5] * len(syn), np.float32)
        out, info = tflite_runner.run_timed(model_path(name, models), x)
        g = dict(out, input=x, roi=rois)
    g["labels"] = labels
    g["ms"] = info["ms"]
    g["load_ms"] = info["load_ms"]
    _cache[key] = g
    return g


def save(out_dir, names=MODELS, models=""):
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    for name in names:
        g = goldens(name, models)
        arrays = {k: v for k, v in g.items() if isinstance(v, np.ndarray)}
        tmp = out_dir / f".{name}.npz.partial"
        with open(tmp, "wb") as f:
            # labels as one 0-d unicode member holding a JSON list (model/io/npz's
            # read_npz_strings reads it; read_npz skips it)
            np.savez(f, labels_json=np.array(json.dumps(g["labels"])), **arrays)
        os.replace(tmp, out_dir / f"{name}.npz")
        meta = {"model": name, "sha256": MODEL_FILES[name][1], "labels": g["labels"],
                "runner": "@tensorflow/tfjs-tflite 0.0.1-alpha.10, 1 thread",
                "ms": g["ms"], "load_ms": g["load_ms"],
                "arrays": {k: list(v.shape) for k, v in arrays.items()}}
        (out_dir / f"{name}.json").write_text(json.dumps(meta, indent=1) + "\n")
    return out_dir


def main(argv):
    import argparse
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", required=True, help="folder for <model>.npz and <model>.json")
    ap.add_argument("--models", default="", help="model folder (default HAPTIC_MODELS / cache)")
    ap.add_argument("--model", action="append", choices=MODELS, help="only these (repeatable)")
    a = ap.parse_args(argv)
    names = a.model or MODELS
    save(a.out, names, a.models)
    for name in names:
        g = goldens(name, a.models)
        print(f"{name}: {len(g['labels'])} inputs, median {np.median(g['ms']):.1f} ms/run "
              f"-> {Path(a.out) / (name + '.npz')}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
