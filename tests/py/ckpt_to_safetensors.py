#!/usr/bin/python3
"""Test tool: a Lightning checkpoint (torch.load) -> the engine's .safetensors.

Used by the tests until `haptic convert` exists, and as an independent check of it. Every
dimension is inferred from the tensor shapes; head counts (which shapes cannot tell) come from
the checkpoint's hyper_parameters (cfg.MODEL.BACKBONE.*.num_heads and
cfg.MODEL.MANO_HEAD.TRANSFORMER_DECODER.heads / dim_head) or from the command line.

usage: ckpt_to_safetensors.py CKPT OUT [--dtype f32|f16] [--vit-heads N] [--dec-heads N]
       [--dim-head N]
"""
import argparse
import re
import sys
import os

import torch

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import safetensors_file  # noqa: E402

DROP = ("discriminator.", "backbone_bg.")


def find(d, key):
    """The first value of `key` anywhere in nested dicts, or None."""
    if isinstance(d, dict):
        if key in d:
            return d[key]
        for v in d.values():
            r = find(v, key)
            if r is not None:
                return r
    return None


def count(sd, pattern):
    idx = {int(m.group(1)) for k in sd for m in [re.match(pattern, k)] if m}
    return max(idx) + 1 if idx else 0


def infer_config(sd, hp, vit_heads=None, dec_heads=None, dim_head=None):
    cfg = (hp or {}).get("cfg", hp or {})
    model = cfg.get("MODEL", {}) if isinstance(cfg, dict) else {}
    backbone = model.get("BACKBONE", {})
    dec_cfg = model.get("MANO_HEAD", {}).get("TRANSFORMER_DECODER", {})
    vit_cfg = find(backbone, "num_heads")
    pe = sd["backbone.pos_embed"]
    pw = sd["backbone.patch_embed.proj.weight"]
    img_size = find(backbone, "img_size") or [256, 192]
    vit = {
        "embed_dim": pe.shape[2],
        "depth": count(sd, r"backbone\.blocks\.(\d+)\."),
        "num_heads": vit_heads or vit_cfg or 16,
        "mlp_dim": sd["backbone.blocks.0.mlp.fc1.weight"].shape[0],
        "patch": pw.shape[2],
        "pad": 2,
        "img_h": img_size[0],
        "img_w": img_size[1],
        "crop_col0": (model.get("IMAGE_SIZE", 256) - img_size[1]) // 2,
        "ln_eps": 1e-6,
    }
    p = "mano_head.transformer."
    L = p + "transformer."
    dec = {
        "dim": sd[p + "pos_embedding"].shape[2],
        "depth": count(sd, re.escape(L) + r"layers\.(\d+)\."),
        "heads": dec_heads or dec_cfg.get("heads", 8),
        "dim_head": dim_head or dec_cfg.get("dim_head", 64),
        "mlp_dim": sd[L + "layers.0.2.fn.net.0.weight"].shape[0],
        "context_dim": sd[L + "layers.0.1.fn.to_kv.weight"].shape[1],
        "num_frames": model.get("NUM_FRAMES", 8),
        "pos_table_len": sd[L + "pos_enc_f.pos_table"].shape[1],
        "npose": sd["mano_head.decpose.weight"].shape[0],
        "nbetas": sd["mano_head.decshape.weight"].shape[0],
        "ncam": sd["mano_head.deccam.weight"].shape[0],
        "aux_dim": sd["mano_head.decaux.weight"].shape[0],
        "ln_eps": 1e-5,
    }
    extra = cfg.get("EXTRA", {}) if isinstance(cfg, dict) else {}
    return vit, dec, float(extra.get("FOCAL_LENGTH", 5000)), int(model.get("IMAGE_SIZE", 256))


def convert(ckpt, out, dtype="f32", **heads):
    ck = torch.load(ckpt, map_location="cpu")
    sd = ck["state_dict"] if "state_dict" in ck else ck
    vit, dec, focal, image_size = infer_config(sd, ck.get("hyper_parameters"), **heads)
    tensors = {}
    for k, v in sd.items():
        if k.startswith(DROP) or k == "initialized":
            continue
        a = v.detach().cpu().contiguous().numpy()
        if dtype == "f16" and a.dtype.kind == "f" and not k.startswith("mano."):
            a = a.astype("float16")
        tensors[k] = a
    meta = {"haptic_config": safetensors_file.config_json(vit, dec, focal, image_size)}
    safetensors_file.write(out, tensors, meta)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("ckpt")
    ap.add_argument("out")
    ap.add_argument("--dtype", choices=["f32", "f16"], default="f32")
    ap.add_argument("--vit-heads", type=int)
    ap.add_argument("--dec-heads", type=int)
    ap.add_argument("--dim-head", type=int)
    a = ap.parse_args()
    convert(a.ckpt, a.out, a.dtype, vit_heads=a.vit_heads, dec_heads=a.dec_heads,
            dim_head=a.dim_head)


if __name__ == "__main__":
    main()
