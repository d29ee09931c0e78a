"""Trajectory metrics of SPEC §7 in plain NumPy, written from the SPEC text alone, to check
`haptic eval`. Lengths in metres; the caller scales."""
import numpy as np


def similarity(src, dst):
    """s, R, t minimising sum |s R src_i + t - dst_i|^2 with det R = +1 (Umeyama 1991)."""
    mu_s, mu_d = src.mean(0), dst.mean(0)
    xs, xd = src - mu_s, dst - mu_d
    var = (xs ** 2).sum(1).mean()
    if var == 0:
        return 1.0, np.eye(3), mu_d - mu_s
    cov = xd.T @ xs / len(src)
    u, d, vt = np.linalg.svd(cov)
    sign = np.ones(3)
    if np.linalg.det(u) * np.linalg.det(vt) < 0:
        sign[2] = -1
    r = u @ np.diag(sign) @ vt
    s = (d * sign).sum() / var
    return s, r, mu_d - s * r @ mu_s


def apply(sim, x):
    s, r, t = sim
    return s * x @ r.T + t


def split_clips(frames, length):
    if frames <= 0:
        return []
    starts = list(range(0, frames, length))
    clips = [[b, min(b + length, frames)] for b in starts]
    if len(clips) > 1 and clips[-1][1] - clips[-1][0] < 2:
        clips.pop()
        clips[-1][1] = frames
    return [tuple(c) for c in clips]


def mpjpe(a, b):
    return np.linalg.norm(a - b, axis=-1).mean()


def clip_metrics(pred, gt, frames, pck=None):
    """pred, gt: (T, J, 3); frames: sorted valid frame indices of one clip (>= 2)."""
    p, g = pred[frames], gt[frames]
    n, j = p.shape[:2]
    out = {}
    ga = similarity(p.reshape(-1, 3), g.reshape(-1, 3))
    p_ga = apply(ga, p.reshape(-1, 3)).reshape(n, j, 3)
    out["GA-MPJPE"] = mpjpe(p_ga, g)
    fa = similarity(p[0], g[0])
    out["FA-MPJPE"] = mpjpe(apply(fa, p.reshape(-1, 3)).reshape(n, j, 3), g)
    out["PA-MPJPE"] = np.mean([mpjpe(apply(similarity(p[i], g[i]), p[i]), g[i]) for i in range(n)])
    pos = {f: i for i, f in enumerate(frames)}
    accs = []
    for f in frames:
        if f - 1 in pos and f + 1 in pos:
            a, b, c = pos[f - 1], pos[f], pos[f + 1]
            acc_p = p_ga[a] - 2 * p_ga[b] + p_ga[c]
            acc_g = g[a] - 2 * g[b] + g[c]
            accs.append(np.linalg.norm(acc_p - acc_g, axis=-1).mean())
    if accs:
        out["ACC-NORM"] = float(np.mean(accs))
    if pck is not None:
        kp_pred, kp_gt, conf, boxes = pck
        side = np.maximum(boxes[frames, 2] - boxes[frames, 0], boxes[frames, 3] - boxes[frames, 1])
        labelled = conf[frames] > 0
        dist = np.linalg.norm(kp_pred[frames] - kp_gt[frames], axis=-1)
        if labelled.sum() > 0:
            for a in (0.05, 0.1, 0.15):
                hit = (dist < a * side[:, None]) & labelled
                out["PCK@%g" % a] = hit.sum() / labelled.sum()
    return out


def evaluate_track(pred, gt, valid, length, pck=None):
    """Returns (list of per-clip dicts, number of skipped clips)."""
    clips, skipped = [], 0
    for b, e in split_clips(len(gt), length):
        frames = [t for t in range(b, e) if valid[t]]
        if len(frames) < 2:
            skipped += 1
            continue
        clips.append(clip_metrics(pred, gt, frames, pck))
    return clips, skipped


NAMES = ["GA-MPJPE", "FA-MPJPE", "PA-MPJPE", "ACC-NORM"]
PCK_NAMES = ["PCK@0.05", "PCK@0.1", "PCK@0.15"]


def summarize(clip_lists, scale, with_pck):
    """Mean over all clips (of all tracks given) where each metric is defined."""
    out = {}
    for name in NAMES + (PCK_NAMES if with_pck else []):
        vals = [c[name] for clips in clip_lists for c in clips if name in c]
        mean = float(np.mean(vals)) if vals else None
        if mean is not None and not name.startswith("PCK"):
            mean *= scale
        out[name] = mean
    return out
