"""`haptic forward` against the project's own PyTorch reference (tests/py/torch_ref.py) on
random-weight models of sizes the fixtures do not cover: odd widths and head counts, T != 8,
B > 1, image mode.

Reference: the torch model in float64. Tolerance, as in ../shared/fixtures/README.md:
max(50 * noise, 1e-5 * max|ref|) per output, where noise = max|f32 - f64| of the same torch model
run in float32 (the float32 noise floor). Backends: $HAPTIC_BACKENDS (default "cpu,vulkan").
"""
import os
import subprocess
import sys
import tempfile

import numpy as np
import torch

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import safetensors_file  # noqa: E402
import torch_ref  # noqa: E402
from torch_ref import Cfg  # noqa: E402

CASES = [
    # odd widths and head counts, T = 5, B = 2
    ("odd", Cfg(vit_dim=36, vit_depth=2, vit_heads=3, vit_mlp=100, dim=48, depth=3, heads=3,
                dim_head=10, mlp_dim=40, B=2, T=5), 11),
    # image mode, several clips, head dim 1 in the ViT's attention
    ("image_mode", Cfg(vit_dim=20, vit_depth=1, vit_heads=20, vit_mlp=52, dim=34, depth=2,
                       heads=5, dim_head=7, mlp_dim=66, B=3, T=1), 12),
    # a longer window than the model's 8, one clip
    ("t12", Cfg(vit_dim=32, vit_depth=2, vit_heads=2, vit_mlp=64, dim=64, depth=2, heads=2,
                dim_head=32, mlp_dim=128, B=1, T=12, num_frames=12), 13),
]


def run_case(name, c, seed, haptic, backends, tmp):
    model = torch_ref.build(c, seed)
    img, orig = torch_ref.random_images(c, seed + 1000)
    sd = {k: v.numpy() for k, v in model.state_dict().items()}
    vit, dec = c.haptic_config()
    wpath = os.path.join(tmp, f"{name}.safetensors")
    safetensors_file.write(wpath, sd, {"haptic_config": safetensors_file.config_json(
        vit, dec, c.focal_length, c.image_size)})
    ipath = os.path.join(tmp, f"{name}_in.npz")
    np.savez(ipath, img=img.numpy(), orig_img=orig.numpy())

    ref32 = torch_ref.forward(model, img, orig)
    m64 = model.double()
    ref64 = torch_ref.forward(m64, img.double(), orig.double())
    ok = True
    for backend in backends:
        opath = os.path.join(tmp, f"{name}_{backend}_out.npz")
        cmd = [haptic, "forward", "--weights", wpath, "--inputs", ipath, "--out", opath,
               "--backend", backend]
        r = subprocess.run(cmd, capture_output=True, text=True)
        if r.returncode != 0:
            print(f"FAIL {name} [{backend}]: {' '.join(cmd)}\n{r.stdout}{r.stderr}")
            ok = False
            continue
        got = np.load(opath)
        print(f"{name} [{backend}] B={c.B} T={c.T} vit {c.vit_dim}/{c.vit_heads}h "
              f"dec {c.dim}/{c.heads}x{c.dim_head}: {r.stderr.strip()}")
        for key, want in ref64.items():
            want = want.numpy()
            noise = float(np.abs(ref32[key].numpy().astype(np.float64) - want).max())
            tol = max(50 * noise, 1e-5 * float(np.abs(want).max()))
            if key not in got.files:
                print(f"  {key:20s} MISSING")
                ok = False
                continue
            if got[key].shape != want.shape:
                print(f"  {key:20s} shape {got[key].shape}, expected {want.shape}")
                ok = False
                continue
            err = float(np.abs(got[key].astype(np.float64) - want).max())
            good = err <= tol
            ok &= good
            print(f"  {key:20s} max err {err:.3e}  tol {tol:.3e}  (noise {noise:.2e})"
                  f"{'' if good else '  FAIL'}")
    return ok


def main():
    haptic = os.environ.get("HAPTIC_BIN")
    if not haptic or not os.path.exists(haptic):
        print("SKIP: HAPTIC_BIN (the haptic program) is not set or missing")
        return 77
    backends = os.environ.get("HAPTIC_BACKENDS", "cpu,vulkan").split(",")
    torch.set_num_threads(2)
    ok = True
    with tempfile.TemporaryDirectory(prefix="haptic_torch_ref_") as tmp:
        for name, c, seed in CASES:
            ok &= run_case(name, c, seed, haptic, backends, tmp)
    print("PASS" if ok else "FAIL")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
