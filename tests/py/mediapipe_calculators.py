"""An independent NumPy reading of the MediaPipe calculators that turn the hand models' raw
outputs into detections, ROIs and landmarks (google/mediapipe, mediapipe/calculators/...), written
from the calculators' semantics for tests/py/test_detect_calculators.py, in float64 and
vectorised where the C++ loops (so the two share no structure).

  tensors/tensors_to_detections_calculator.cc   decode()
  util/non_max_suppression_calculator.cc        weighted_nms()
  util/detection_letterbox_removal_calculator.cc unletterbox_detections()
  util/detections_to_rects_calculator.cc +
  util/rect_transformation_calculator.cc        palm_rect()
  tensor/tensors_to_landmarks_calculator.cc +
  util/landmark_letterbox_removal_calculator.cc +
  util/landmark_projection_calculator.cc +
  util/world_landmark_projection_calculator.cc  project()
  modules/hand_landmark/calculators/hand_landmarks_to_rect_calculator.cc  landmark_rect()

Detections are rows [xmin, ymin, width, height, score, kx0, ky0, ..., kx6, ky6]; rects are
[cx, cy, w, h, rotation] normalised to the image.
"""
import numpy as np

F32_MIN = float(np.finfo(np.float32).tiny)   # numeric_limits<float>::min()
F32_MAX = float(np.finfo(np.float32).max)


def anchors():
    """ssd_anchors_calculator.cc for palm_detection_cpu.pbtxt: strides 8, 16, 16, 16 on 192 px;
    layers of equal stride share a grid; 2 anchors (aspect 1 + interpolated) per layer and cell."""
    out = []
    strides = [8, 16, 16, 16]
    i = 0
    while i < len(strides):
        j = i
        while j < len(strides) and strides[j] == strides[i]:
            j += 1
        n = int(np.ceil(192 / strides[i]))
        per_cell = 2 * (j - i)
        ys, xs = np.meshgrid((np.arange(n) + 0.5) / n, (np.arange(n) + 0.5) / n, indexing="ij")
        grid = np.stack([xs.ravel(), ys.ravel()], 1)
        out.append(np.repeat(grid, per_cell, axis=0))
        i = j
    return np.concatenate(out, 0)


def norm_rad(a):
    return a - 2 * np.pi * np.floor((a + np.pi) / (2 * np.pi))


def decode(reg, logits, min_score=0.5, clip=100.0):
    """reg (2016, 18), logits (2016,) -> detections in anchor order."""
    reg = reg.astype(np.float64)
    a = anchors()
    score = 1.0 / (1.0 + np.exp(-np.clip(logits.astype(np.float64), -clip, clip)))
    xc = reg[:, 0] / 192 + a[:, 0]
    yc = reg[:, 1] / 192 + a[:, 1]
    w = reg[:, 2] / 192
    h = reg[:, 3] / 192
    kx = reg[:, 4::2] / 192 + a[:, :1]
    ky = reg[:, 5::2] / 192 + a[:, 1:2]
    kp = np.stack([kx, ky], 2).reshape(-1, 14)
    with np.errstate(invalid="ignore"):
        keep = (score >= min_score) & (w >= 0) & (h >= 0)
    det = np.concatenate([np.stack([xc - w / 2, yc - h / 2, w, h, score], 1), kp], 1)
    return det[keep]


def iou_matrix(boxes, box):
    """IoU of every [x1,y1,x2,y2] row with one box; 0 for disjoint/touching/no-union."""
    iw = np.minimum(boxes[:, 2], box[2]) - np.maximum(boxes[:, 0], box[0])
    ih = np.minimum(boxes[:, 3], box[3]) - np.maximum(boxes[:, 1], box[1])
    disjoint = (iw < 0) | (ih < 0)
    inter = np.clip(iw, 0, None) * np.clip(ih, 0, None)
    union = ((boxes[:, 2] - boxes[:, 0]) * (boxes[:, 3] - boxes[:, 1])
             + (box[2] - box[0]) * (box[3] - box[1]) - inter)
    with np.errstate(invalid="ignore", divide="ignore"):
        iou = np.where(union > 0, inter / union, 0.0)
    return np.where(disjoint, 0.0, iou)


def weighted_nms(det, thr=0.3):
    order = np.argsort(-det[:, 4], kind="stable")
    rem = det[order]
    out = []
    while len(rem):
        corners = np.stack([rem[:, 0], rem[:, 1], rem[:, 0] + rem[:, 2], rem[:, 1] + rem[:, 3]], 1)
        sim = iou_matrix(corners, corners[0])
        cand = sim > thr
        top = rem[0].copy()
        if cand.any():
            c, wts = corners[cand], rem[cand, 4:5]
            tot = wts.sum()
            mean_box = (c * wts).sum(0) / tot
            top[0:2] = mean_box[0:2]
            top[2:4] = mean_box[2:4] - mean_box[0:2]
            top[5:] = (rem[cand, 5:] * wts).sum(0) / tot
        out.append(top)
        if not cand.any():
            break
        rem = rem[~cand]
    return np.array(out).reshape(-1, 19)


def unletterbox_detections(det, pad):
    l, t, r, b = pad
    d = det.copy()
    sx, sy = 1 - l - r, 1 - t - b
    d[:, 0] = (d[:, 0] - l) / sx
    d[:, 1] = (d[:, 1] - t) / sy
    d[:, 2] /= sx
    d[:, 3] /= sy
    d[:, 5::2] = (d[:, 5::2] - l) / sx
    d[:, 6::2] = (d[:, 6::2] - t) / sy
    return d


def transform(rect, W, H, scale, shift_y):
    """RectTransformationCalculator, shift_x 0, square_long."""
    cx, cy, w, h, rot = rect
    # The shift is along the rectangle's own y axis, in pixels.
    cx = cx - h * H * shift_y * np.sin(rot) / W
    cy = cy + h * H * shift_y * np.cos(rot) / H
    side = max(w * W, h * H)
    return np.array([cx, cy, side / W * scale, side / H * scale, rot])


def palm_rect(d, W, H):
    w0 = np.array([d[5] * W, d[6] * H])
    m2 = np.array([d[9] * W, d[10] * H])
    v = m2 - w0
    rot = norm_rad(np.pi / 2 - np.arctan2(-v[1], v[0]))
    return transform((d[0] + d[2] / 2, d[1] + d[3] / 2, d[2], d[3], rot), W, H, 2.6, -0.5)


def rot2(a):
    return np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])


def project(xyz, world, rect, pad):
    """Raw (63,), (63,) -> image-normalised landmarks (21, 3) and rotated world (21, 3)."""
    p = xyz.astype(np.float64).reshape(21, 3) / 224.0
    p[:, 2] /= 0.4
    l, t, r, b = pad
    p[:, 0] = (p[:, 0] - l) / (1 - l - r)
    p[:, 1] = (p[:, 1] - t) / (1 - t - b)
    p[:, 2] /= (1 - l - r)
    cx, cy, w, h, rot = rect
    R = rot2(rot)
    xy = (p[:, :2] - 0.5) @ R.T * np.array([w, h]) + np.array([cx, cy])
    norm = np.concatenate([xy, p[:, 2:] * w], 1)
    wl = world.astype(np.float64).reshape(21, 3)
    wxy = wl[:, :2] @ R.T
    return norm, np.concatenate([wxy, wl[:, 2:]], 1)


def landmark_rect(norm, W, H):
    """hand_landmark_landmarks_to_roi.pbtxt on (21, 3) image-normalised landmarks."""
    sub = norm[[0, 1, 2, 3, 5, 6, 9, 10, 13, 14, 17, 18], :2]
    px = sub * np.array([W, H])
    target = (px[4] + px[8]) / 2 / 2 + px[6] / 2
    v = target - px[0]
    rot = norm_rad(np.pi / 2 - np.arctan2(-v[1], v[0]))
    # Maxima start at the smallest positive float, as in MediaPipe.
    mx = np.maximum(sub.max(0), F32_MIN)
    mn = np.minimum(sub.min(0), F32_MAX)
    centre = (mx + mn) / 2
    q = ((sub - centre) * np.array([W, H])) @ rot2(norm_rad(-rot)).T
    qmx = np.maximum(q.max(0), F32_MIN)
    qmn = q.min(0)
    qc = (qmx + qmn) / 2
    c = rot2(rot) @ qc + centre * np.array([W, H])
    size = (qmx - qmn) / np.array([W, H])
    return transform((c[0] / W, c[1] / H, size[0], size[1], rot), W, H, 2.0, -0.1)
