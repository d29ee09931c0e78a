#!/usr/bin/python3
"""PyTorch baseline for `haptic bench`: the same HaPTIC configuration (SPEC §1), random
weights, the same thread count, frames per second for one window and for a sequence of windows.

Uses tests/py/torch_ref.py, the project's own SPEC-based PyTorch model (official key names).
Set up as well as PyTorch allows on a CPU: torch.set_num_threads(threads), inference mode,
OMP_WAIT_POLICY=PASSIVE, and glibc malloc kept from returning freed activations to the kernel
and backed by huge pages (GLIBC_TUNABLES glibc.malloc.hugetlb=1, mmap_threshold and
trim_threshold 4 GiB), which doubles its speed on this machine; the caller sets both before the
interpreter starts, as OpenMP and glibc read them once.
Prints one JSON object per line:
  {"kind": "torch", "frames": F, "windows": W, "seconds": s, "fps": F/s, "peak_rss_mb": ...}
"""
import argparse
import json
import os
import resource
import sys
import time

import torch

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tests", "py"))
import torch_ref  # noqa: E402


def cfg_from_haptic(j, B, T):
    v, d = j["vit"], j["decoder"]
    if v["img_h"] != j["image_size"] or v["crop_col0"] != (j["image_size"] - v["img_w"]) // 2:
        raise SystemExit("torch_baseline: only the centred square-image crop of the released "
                         "model is supported (img_h == image_size, crop_col0 centred)")
    return torch_ref.Cfg(vit_dim=v["embed_dim"], vit_depth=v["depth"], vit_heads=v["num_heads"],
                         vit_mlp=v["mlp_dim"], dim=d["dim"], depth=d["depth"], heads=d["heads"],
                         dim_head=d["dim_head"], mlp_dim=d["mlp_dim"], B=B, T=T,
                         npose=d["npose"], nbetas=d["nbetas"], aux_dim=d["aux_dim"],
                         pos_table_len=d["pos_table_len"], num_frames=d["num_frames"],
                         patch=v["patch"], pad=v["pad"], image_size=j["image_size"],
                         img_w=v["img_w"], focal_length=j["focal_length"])


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", required=True, help="haptic ModelConfig as JSON")
    ap.add_argument("--threads", type=int, required=True)
    ap.add_argument("--windows", type=int, default=2, help="windows in the sequence")
    ap.add_argument("--frames", type=int, default=8, help="frames per window (T)")
    ap.add_argument("--clips", type=int, default=1, help="clips per window (B)")
    ap.add_argument("--device", default="cpu", help="cpu, or cuda on a GPU machine")
    ap.add_argument("--dtype", default="float32", choices=["float32", "float16", "bfloat16"],
                    help="weights and activations (half types on a GPU)")
    a = ap.parse_args()
    torch.set_num_threads(a.threads)
    c = cfg_from_haptic(json.loads(a.config), a.clips, a.frames)
    dtype = getattr(torch, a.dtype)
    model = torch_ref.build(c, 0).eval().to(device=a.device, dtype=dtype)
    img, orig = (x.to(device=a.device, dtype=dtype) for x in torch_ref.random_images(c, 1))
    cuda = a.device.startswith("cuda")
    if cuda:
        torch.backends.cuda.matmul.allow_tf32 = False  # float32 means float32, as on the CPU
        torch.backends.cudnn.allow_tf32 = False

    def window():
        with torch.inference_mode():
            torch_ref.forward(model, img, orig)
        if cuda:
            torch.cuda.synchronize()  # a window ends when its results exist

    def report(windows, seconds):
        frames = windows * a.clips * a.frames
        rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
        print(json.dumps({"kind": "torch", "frames": frames, "windows": windows,
                          "seconds": seconds, "fps": frames / seconds, "threads": a.threads,
                          "device": a.device, "dtype": a.dtype,
                          "torch": torch.__version__, "peak_rss_mb": rss}), flush=True)

    t0 = time.perf_counter()
    window()  # the first window, cold, as a one-window run sees it
    report(1, time.perf_counter() - t0)
    if a.windows > 0:
        t0 = time.perf_counter()
        for _ in range(a.windows):
            window()
        report(a.windows, time.perf_counter() - t0)


if __name__ == "__main__":
    main()
