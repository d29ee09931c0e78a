"""Python references of the CPU stages of `haptic run` (SPEC §3 and §4), written from SPEC.md.

Float32 wherever the SPEC says so (numpy float32 scalars and arrays keep float32 arithmetic);
the smoothing runs the objective with torch autograd and torch.optim.AdamW in float32; the
crops use python3-opencv (the same OpenCV as the C++ side).
"""
import numpy as np

f32 = np.float32


# §3.1 gap filling -------------------------------------------------------------------------------
def fill_gaps(boxes, has_box):
    """boxes (N,4) float32, has_box (N,) bool -> (filled (N,4) float32, valid) or None."""
    n = len(boxes)
    have = np.flatnonzero(has_box)
    if n == 0 or 2 * len(have) < n:
        return None
    out = np.array(boxes, dtype=f32).copy()
    b64 = np.asarray(boxes, dtype=np.float64)
    cen = 0.5 * (b64[:, :2] + b64[:, 2:])
    size = b64[:, 2:] - b64[:, :2]
    for t in range(n):
        if has_box[t]:
            continue
        before = have[have < t]
        after = have[have > t]
        if len(before) == 0:
            out[t] = boxes[after[0]]
        elif len(after) == 0:
            out[t] = boxes[before[-1]]
        else:
            a, b = before[-1], after[0]
            u = (t - a) / (b - a)
            c = cen[a] + u * (cen[b] - cen[a])
            s = size[a] + u * (size[b] - size[a])
            out[t] = np.concatenate([c - 0.5 * s, c + 0.5 * s]).astype(f32)
    return out, np.asarray(has_box, dtype=bool).copy()


def centre_scale(boxes):
    b = np.asarray(boxes, dtype=f32)
    centre = (b[:, :2] + b[:, 2:]) / f32(2)
    scale = (b[:, 2:] - b[:, :2]) * f32(1.5) / f32(100)
    return centre.astype(f32), scale.astype(f32)


# §3.2 the official smoothing --------------------------------------------------------------------
def smooth_official(centre, scale, steps=1000):
    """The SPEC's objective minimised by torch.optim.AdamW in float32; returns c + dc, s + ds."""
    import torch

    c = torch.from_numpy(np.asarray(centre, dtype=f32).copy())
    s = torch.from_numpy(np.asarray(scale, dtype=f32).copy())
    dc = torch.zeros_like(c, requires_grad=True)
    ds = torch.zeros_like(s, requires_grad=True)
    opt = torch.optim.AdamW([dc, ds], lr=1e-3, betas=(0.9, 0.999), eps=1e-8, weight_decay=0.01)

    def second_diff(x):
        return x[2:] - 2 * x[1:-1] + x[:-2]

    for _ in range(steps):
        opt.zero_grad()
        loss = (0.02 * torch.norm(second_diff(c + dc)) + 10 * torch.norm(second_diff(s + ds))
                + 0.05 * (0.02 * torch.norm(dc) + 10 * torch.norm(ds)))
        loss.backward()
        opt.step()
    with torch.no_grad():
        return (c + dc).numpy().copy(), (s + ds).numpy().copy()


# §3.3 crop sides ---------------------------------------------------------------------------------
def crop_sides(scale, box_scale=1.0):
    s = np.asarray(scale, dtype=f32)
    return (f32(200) * np.maximum(s[:, 0], s[:, 1]) * f32(box_scale)).astype(f32)


def window_box_size(sides, slot_frames):
    acc = f32(0)
    for f in slot_frames:
        acc = f32(acc + sides[f])
    return f32(acc / f32(len(slot_frames)))


# §3.6 windows ------------------------------------------------------------------------------------
def make_windows(n, T):
    """Windows of T slots with stride T-1 until every frame is covered; padded by repetition."""
    stride = T - 1 if T > 1 else 1
    windows = []
    start = 0
    while True:
        windows.append([min(start + s, n - 1) for s in range(T)])
        if start + T >= n:
            return windows
        start += stride


def write_back(windows, n):
    """(window, slot) per frame: slots 0..T-1 of the first window, 1..T-1 of the others, in order,
    a later write replacing an earlier one."""
    ref = [None] * n
    for k, w in enumerate(windows):
        first = 0 if (k == 0 or len(w) == 1) else 1
        for s in range(first, len(w)):
            ref[w[s]] = (k, s)
    return np.array(ref, dtype=np.int64)


# §3.4/3.5 crops ----------------------------------------------------------------------------------
MEAN = np.array([0.485, 0.456, 0.406])
STD = np.array([0.229, 0.224, 0.225])


def crop_patch(rgb, cx, cy, side, left):
    import cv2

    img = rgb
    cx, cy, side = f32(cx), f32(cy), f32(side)
    W = rgb.shape[1]
    if left:
        img = np.ascontiguousarray(rgb[:, ::-1, :])
        cx = f32(f32(W) - cx) - f32(1)
    half = f32(side / f32(2))
    src = np.array([[cx, cy], [cx, f32(cy + half)], [f32(cx + half), cy]], dtype=f32)
    dst = np.array([[128, 128], [128, 256], [256, 128]], dtype=f32)
    m = cv2.getAffineTransform(src, dst)
    return cv2.warpAffine(img, m, (256, 256), flags=cv2.INTER_LINEAR,
                          borderMode=cv2.BORDER_CONSTANT, borderValue=0)


def full_frame_patch(rgb, left):
    H, W = rgb.shape[:2]
    return crop_patch(rgb, f32(W) / f32(2), f32(H) / f32(2), f32(max(W, H)), left)


def normalise(patch):
    mean = (255 * MEAN).astype(f32)
    std = (255 * STD).astype(f32)
    x = (patch.astype(f32) - mean) / std
    return np.ascontiguousarray(x.transpose(2, 0, 1)).astype(f32)


# §4 trajectory -----------------------------------------------------------------------------------
def default_intrinsics(W, H):
    f = f32(np.sqrt(float(W) * W + float(H) * H))
    return np.array([f, f, f32(W) / f32(2), f32(H) / f32(2)], dtype=f32)


def _translation(ux, uy, cx, cy, b, tz, W, H, intr):
    w2, h2 = f32(W) / f32(2), f32(H) / f32(2)
    px, py = intr[2], intr[3]
    tx = ux + f32(2) * (cx - w2) / b - f32(2) * (px - w2) / b
    ty = uy + f32(2) * (cy - h2) / b - f32(2) * (py - h2) / b
    return np.array([tx, ty, tz], dtype=f32)


def uplift(pred_cam, pred_depth, slot_centre, box_size, W, H, intr, left, mode):
    """pred_cam (K,T,3), pred_depth (K,T), slot_centre (K,T,2), box_size (K,) -> t (K,T,3)."""
    pred_cam = np.asarray(pred_cam, f32)
    pred_depth = np.asarray(pred_depth, f32)
    K, T = pred_depth.shape
    f = f32(intr[0])
    out = np.zeros((K, T, 3), f32)

    def centre(k, s):
        cx, cy = f32(slot_centre[k, s, 0]), f32(slot_centre[k, s, 1])
        return (f32(f32(W) - cx) if left else cx), cy

    def weak(k, s):
        sc, ux, uy = pred_cam[k, s]
        b = f32(box_size[k]) * sc
        tz = f32(2) * f / b
        cx, cy = centre(k, s)
        return _translation(ux, uy, cx, cy, b, tz, W, H, intr)

    z0 = None
    for k in range(K):
        if mode == "weak2full":
            for s in range(T):
                out[k, s] = weak(k, s)
            continue
        if k == 0:
            z0 = weak(0, 0)[2]
        d0 = pred_depth[k, 0]
        for s in range(T):
            d = f32(pred_depth[k, s] - d0) + z0
            b = f32(2) * f / d
            cx, cy = centre(k, s)
            _, ux, uy = pred_cam[k, s]
            out[k, s] = _translation(ux, uy, cx, cy, b, d, W, H, intr)
        z0 = out[k, T - 1, 2]
    return out


def to_camera(points, t, left):
    p = (np.asarray(points, f32) + np.asarray(t, f32)).astype(f32)
    if left:
        p[..., 0] = -p[..., 0]
    return p


def project(points, intr):
    f = f32(intr[0])
    u = f * points[..., 0] / points[..., 2] + f32(intr[2])
    v = f * points[..., 1] / points[..., 2] + f32(intr[3])
    return np.stack([u, v], -1).astype(f32)
