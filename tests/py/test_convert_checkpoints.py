"""`haptic convert` on checkpoints written by torch.save itself.

* tiny.ckpt (fixture, when present): every converted tensor equals torch's value, f32 and f16.
* A crafted Lightning-style checkpoint at odd sizes whose hyper_parameters hold OmegaConf
  DictConfig / Lightning AttributeDict / defaultdict / set objects (stand-in classes under
  the real module names, since omegaconf is not installed), with shared storages, storage
  offsets and non-contiguous tensors: converts, protocol 2 and 4, any top folder name.
* Checkpoints carrying subprocess.Popen, os.system or eval are refused with the global named,
  nothing runs, no output appears; --allow-global turns the refusal into an inert placeholder.
"""
import collections
import json
import os
import subprocess
import sys
import tempfile
import types
import zipfile

import numpy as np
import torch

from checks import check, failures

BIN = os.environ.get("HAPTIC_BIN")
FIX = os.environ.get("HAPTIC_FIXTURES", "")
if not BIN or not os.path.exists(BIN):
    print("SKIP: HAPTIC_BIN not set (the haptic program is not built)")
    sys.exit(77)


def convert(*args):
    p = subprocess.run([BIN, "convert", *args], capture_output=True, text=True)
    return p.returncode, p.stdout + p.stderr


def read_safetensors(path):
    with open(path, "rb") as f:
        n = int.from_bytes(f.read(8), "little")
        header = json.loads(f.read(n))
        data = f.read()
    meta = header.pop("__metadata__", {})
    dt = {"F32": np.float32, "F16": np.float16, "I64": np.int64, "BOOL": np.bool_,
          "F64": np.float64, "I32": np.int32}
    out = {}
    for k, v in header.items():
        b, e = v["data_offsets"]
        out[k] = np.frombuffer(data[b:e], dtype=dt[v["dtype"]]).reshape(v["shape"])
    return out, meta


TRAINING = ("discriminator.", "backbone_bg.")


def expected_from_torch(sd):
    """What convert must keep: everything but the training-only keys, as numpy (via an npz)."""
    keep = {k: v.detach().contiguous().numpy() for k, v in sd.items()
            if not k.startswith(TRAINING) and k != "initialized"}
    path = os.path.join(tmp, "expected.npz")
    np.savez(path, **keep)
    z = np.load(path)
    return {k: z[k] for k in z.files}


def compare_f32(out_path, sd, label):
    got, meta = read_safetensors(out_path)
    want = expected_from_torch(sd)
    check(set(got) == set(want), f"{label}: same keys ({len(got)} vs {len(want)}; "
          f"extra {sorted(set(got) - set(want))[:3]}, missing {sorted(set(want) - set(got))[:3]})")
    bad = [k for k in want if k in got and (got[k].dtype != want[k].dtype or got[k].shape != want[k].shape
                                            or not np.array_equal(got[k], want[k]))]
    check(not bad, f"{label}: every tensor equals torch's values exactly (bad: {bad[:5]})")
    check("haptic_config" in meta, f"{label}: metadata holds haptic_config")
    return json.loads(meta.get("haptic_config", "{}"))


def compare_f16(out_path, sd, label):
    got, _ = read_safetensors(out_path)
    want = expected_from_torch(sd)
    bad = []
    for k, w in want.items():
        g = got.get(k)
        if g is None:
            bad.append(k)
            continue
        if w.dtype.kind == "f" and not k.startswith("mano."):
            ok = g.dtype == np.float16 and np.array_equal(g.view(np.uint16),
                                                          torch.from_numpy(w).half().numpy().view(np.uint16))
        else:
            ok = g.dtype == w.dtype and np.array_equal(g, w)
        if not ok:
            bad.append(k)
    check(not bad, f"{label}: f16 network tensors equal torch's .half() bit for bit, mano.* and ints "
          f"unchanged (bad: {bad[:5]})")


# ---------------------------------------------------------------- stand-in classes
def module(name):
    parts = name.split(".")
    for i in range(1, len(parts) + 1):
        n = ".".join(parts[:i])
        if n not in sys.modules:
            sys.modules[n] = types.ModuleType(n)
            if i > 1:
                setattr(sys.modules[".".join(parts[:i - 1])], parts[i - 1], sys.modules[n])
    return sys.modules[name]


def standin(modname, clsname, base=object):
    m = module(modname)
    cls = type(clsname, (base,), {"__module__": modname})
    setattr(m, clsname, cls)
    return cls


ContainerMetadata = standin("omegaconf.base", "ContainerMetadata")
Metadata = standin("omegaconf.base", "Metadata")
AnyNode = standin("omegaconf.nodes", "AnyNode")
DictConfigCls = standin("omegaconf.dictconfig", "DictConfig")
ListConfigCls = standin("omegaconf.listconfig", "ListConfig")
AttributeDict = standin("pytorch_lightning.utilities.parsing", "AttributeDict", dict)
import typing  # noqa: E402


def node(v):
    n = AnyNode()
    md = Metadata()
    md.__dict__.update(ref_type=typing.Any, object_type=None, optional=True, key=None, flags={})
    n.__dict__.update(_metadata=md, _parent=None, _val=v)
    return n


def dictconfig(d):
    # The state OmegaConf 2.x pickles: metadata, parent, flags cache and the content of nodes.
    c = DictConfigCls()
    md = ContainerMetadata()
    md.__dict__.update(ref_type=typing.Any, object_type=dict, optional=True, key=None,
                       flags={}, key_type=typing.Any, element_type=typing.Any)
    content = {}
    for k, v in d.items():
        if isinstance(v, dict):
            content[k] = dictconfig(v)
        elif isinstance(v, list):
            lc = ListConfigCls()
            lc.__dict__.update(_metadata=md, _parent=None, _content=[node(x) for x in v])
            content[k] = lc
        else:
            content[k] = node(v)
    c.__dict__.update(_metadata=md, _parent=None, _flags_cache={}, _content=content)
    return c


# ---------------------------------------------------------------- a state_dict in official naming
def make_state_dict(C, vdepth, mlp, D, ddepth, inner, dmlp, table=30, seed=0):
    g = torch.Generator().manual_seed(seed)
    r = lambda *s: torch.randn(*s, generator=g)  # noqa: E731
    sd = collections.OrderedDict()
    sd["initialized"] = torch.tensor(True)
    sd["backbone.pos_embed"] = r(1, 193, C)
    sd["backbone.patch_embed.proj.weight"] = r(C, 3, 16, 16)
    sd["backbone.patch_embed.proj.bias"] = r(C)
    for i in range(vdepth):
        b = f"backbone.blocks.{i}."
        # norm weight and bias are two views of one storage (offsets 0 and C).
        nb = r(2 * C)
        sd[b + "norm1.weight"], sd[b + "norm1.bias"] = nb[:C], nb[C:]
        # A transposed (non-contiguous) weight: stride (1, 3C).
        sd[b + "attn.qkv.weight"] = r(C, 3 * C).t()
        sd[b + "attn.qkv.bias"] = r(3 * C)
        sd[b + "attn.proj.weight"] = r(C, C)
        sd[b + "attn.proj.bias"] = r(C)
        sd[b + "norm2.weight"] = r(C)
        sd[b + "norm2.bias"] = r(C)
        # Every other row of a larger matrix: offset 0, stride (2C, 1).
        sd[b + "mlp.fc1.weight"] = r(2 * mlp, C)[::2]
        sd[b + "mlp.fc1.bias"] = r(mlp)
        sd[b + "mlp.fc2.weight"] = r(C, mlp)
        sd[b + "mlp.fc2.bias"] = r(C)
    sd["backbone.last_norm.weight"] = r(C)
    sd["backbone.last_norm.bias"] = r(C)
    h = "mano_head."
    t = h + "transformer.transformer."
    sd[h + "init_hand_pose"] = r(1, 96)
    sd[h + "init_betas"] = r(1, 10)
    sd[h + "init_cam"] = r(1, 3)
    sd[h + "init_aux"] = torch.zeros(1, 1)
    sd[h + "transformer.pos_embedding"] = r(1, 1, D)
    sd[h + "transformer.to_token_embedding.weight"] = r(D, 1)
    sd[h + "transformer.to_token_embedding.bias"] = r(D)
    sd[h + "transformer.pos_enc_f.pos_table"] = r(1, table, 64)

    def norm(p):
        sd[p + "norm.weight"] = r(D)
        sd[p + "norm.bias"] = r(D)

    def sa(p):
        norm(p)
        sd[p + "fn.to_qkv.weight"] = r(3 * inner, D)
        sd[p + "fn.to_out.0.weight"] = r(D, inner)
        sd[p + "fn.to_out.0.bias"] = r(D)

    def ca(p):
        norm(p)
        # A slice at a non-zero storage offset.
        big = r(3 * inner * C)
        sd[p + "fn.to_kv.weight"] = big[inner * C: 3 * inner * C].view(2 * inner, C)
        sd[p + "fn.to_q.weight"] = r(inner, D)
        sd[p + "fn.to_out.0.weight"] = r(D, inner)
        sd[p + "fn.to_out.0.bias"] = r(D)

    for i in range(ddepth):
        p = f"{t}layers.{i}."
        sa(p + "0.")
        ca(p + "1.")
        norm(p + "2.")
        sd[p + "2.fn.net.0.weight"] = r(dmlp, D)
        sd[p + "2.fn.net.0.bias"] = r(dmlp)
        sd[p + "2.fn.net.3.weight"] = r(D, dmlp)
        sd[p + "2.fn.net.3.bias"] = r(D)
    for i in range(ddepth):
        sa(f"{t}cross_view_layers.{i}.0.")
    for i in range(ddepth):
        ca(f"{t}global_layers.{i}.0.")
    sd[t + "pos_enc_f.pos_table"] = r(1, table, D)
    for name, n in (("decpose", 96), ("decshape", 10), ("deccam", 3), ("decaux", 1)):
        sd[h + name + ".weight"] = r(n, D)
        sd[h + name + ".bias"] = r(n)
    sd["discriminator.D_conv1.weight"] = r(32, 9, 1, 1)
    sd["mano.v_template"] = r(778, 3)
    sd["mano.faces_tensor"] = torch.randint(0, 778, (1538, 3), generator=g)
    sd["mano.parents"] = torch.tensor([-1, 0, 1, 2, 0, 4, 5, 0, 7, 8, 0, 10, 11, 0, 13, 14])
    # The shared backbone: backbone_bg.* are the very same tensors (one storage each).
    for k in [k for k in sd if k.startswith("backbone.")]:
        sd["backbone_bg." + k[len("backbone."):]] = sd[k]
    # Parameters go through torch._utils._rebuild_parameter.
    sd["backbone.last_norm.weight"] = torch.nn.Parameter(sd["backbone.last_norm.weight"])
    sd._metadata = collections.OrderedDict({"": {"version": 1}})
    return sd


def repack(src, dst, top):
    """The same archive under another top folder (newer torch writes archive/)."""
    with zipfile.ZipFile(src) as zi, zipfile.ZipFile(dst, "w", zipfile.ZIP_STORED) as zo:
        for info in zi.infolist():
            zo.writestr(top + "/" + info.filename.split("/", 1)[1], zi.read(info.filename))


tmp = tempfile.mkdtemp(prefix="haptic_convert_")

# ---------------------------------------------------------------- the fixture
tiny = os.path.join(FIX, "tiny.ckpt")
check(os.path.exists(tiny), f"fixture tiny.ckpt present in HAPTIC_FIXTURES ({FIX!r}; tests/fixtures, assembled by CMake)")
if os.path.exists(tiny):
    sd = torch.load(tiny, map_location="cpu")["state_dict"]
    out = os.path.join(tmp, "tiny.safetensors")
    rc, log = convert("--checkpoint", tiny, "--out", out)
    check(rc != 0 and "backbone.patch_embed.proj.weight" in log and "--config" in log,
          "tiny.ckpt without head counts is refused naming the tensor and --config")
    check(not os.path.exists(out), "no output file after an error")
    rc, log = convert("--checkpoint", tiny, "--out", out, "--vit-heads", "4", "--dec-heads", "4",
                      "--dec-dim-head", "32")
    check(rc == 0, "tiny.ckpt converts with explicit heads: " + log.strip()[-300:])
    if rc == 0:
        cfg = compare_f32(out, sd, "tiny f32")
        check(cfg["vit"]["num_heads"] == 4 and cfg["decoder"]["heads"] == 4 and
              cfg["decoder"]["dim_head"] == 32 and cfg["vit"]["embed_dim"] == 64 and
              cfg["decoder"]["dim"] == 128 and cfg["decoder"]["num_frames"] == 8,
              "tiny config: " + json.dumps(cfg))
    out16 = os.path.join(tmp, "tiny16.safetensors")
    rc, log = convert("--checkpoint", tiny, "--out", out16, "--dtype", "f16", "--vit-heads", "4")
    check(rc == 0, "tiny.ckpt converts to f16 (decoder heads from hyper_parameters): " + log.strip()[-300:])
    if rc == 0:
        compare_f16(out16, sd, "tiny f16")
    rc, log = convert("--checkpoint", tiny, "--out", out, "--vit-heads", "5")
    check(rc != 0 and "do not divide" in log, "5 ViT heads for width 64 is refused: " + log.strip()[-200:])

# ---------------------------------------------------------------- crafted, Lightning-style
C, VD, MLP, D, DD, INNER, DMLP = 48, 2, 80, 40, 2, 24, 56   # ViT 3 heads x 16; decoder 2 x 12
sd = make_state_dict(C, VD, MLP, D, DD, INNER, DMLP)
cfg = dictconfig({"MODEL": {"NUM_FRAMES": 6, "IMAGE_SIZE": 256,
                            "MANO_HEAD": {"TRANSFORMER_DECODER": {"heads": 2, "dim_head": 12, "dim": D}},
                            "IMAGE_MEAN": [0.485, 0.456, 0.406]}})
hp = AttributeDict(cfg=cfg, tags={"a", "b"}, frozen=frozenset([1, 2]),
                   counts=collections.defaultdict(list, {"x": [1]}), any=typing.Any)
ckpt = {"epoch": 3, "global_step": 100, "pytorch-lightning_version": "1.9.0", "state_dict": sd,
        "hyper_parameters": hp, "optimizer_states": [{"state": {}, "lr": 1e-4}]}
yaml = os.path.join(tmp, "config.yaml")
with open(yaml, "w") as f:
    f.write("MODEL:\n  BACKBONE:\n    VIT:\n      num_heads: 3\n")
for proto in (2, 4):
    path = os.path.join(tmp, f"crafted_p{proto}.ckpt")
    torch.save(ckpt, path, pickle_protocol=proto)
    out = os.path.join(tmp, f"crafted_p{proto}.safetensors")
    rc, log = convert("--checkpoint", path, "--out", out, "--config", yaml)
    check(rc == 0, f"protocol {proto}: DictConfig/AttributeDict hyper_parameters convert: " + log.strip()[-300:])
    if rc == 0:
        c = compare_f32(out, sd, f"crafted p{proto}")
        check(c["vit"]["num_heads"] == 3 and c["decoder"]["heads"] == 2 and c["decoder"]["dim_head"] == 12
              and c["decoder"]["num_frames"] == 6 and c["vit"]["mlp_dim"] == MLP and
              c["decoder"]["mlp_dim"] == DMLP and c["decoder"]["depth"] == DD,
              f"crafted p{proto}: heads from config.yaml + hyper_parameters, window 6: " + json.dumps(c))
archive = os.path.join(tmp, "archive_top.ckpt")
repack(os.path.join(tmp, "crafted_p2.ckpt"), archive, "archive")
out = os.path.join(tmp, "archive_top.safetensors")
rc, log = convert("--checkpoint", archive, "--out", out, "--config", yaml)
check(rc == 0, "top folder 'archive/' is taken from the first entry: " + log.strip()[-200:])
if rc == 0:
    compare_f32(out, sd, "archive/ top folder")
out16 = os.path.join(tmp, "crafted16.safetensors")
rc, log = convert("--checkpoint", os.path.join(tmp, "crafted_p2.ckpt"), "--out", out16, "--config", yaml,
                  "--dtype", "f16")
check(rc == 0, "crafted converts to f16")
if rc == 0:
    compare_f16(out16, sd, "crafted f16")
bad_yaml = os.path.join(tmp, "bad.yaml")
with open(bad_yaml, "w") as f:
    f.write("MODEL:\n  BACKBONE:\n    VIT:\n      num_heads: 3\n  MANO_HEAD:\n    TRANSFORMER_DECODER:\n"
            "      heads: 5\n      dim_head: 12\n")
rc, log = convert("--checkpoint", os.path.join(tmp, "crafted_p2.ckpt"), "--out", out, "--config", bad_yaml)
check(rc != 0 and "to_q.weight" in log and "5 x dim_head 12" in log,
      "a config.yaml that contradicts the shapes names the tensor: " + log.strip()[-250:])

# ---------------------------------------------------------------- hostile globals
marker = os.path.join(tmp, "ran")


class Evil:
    def __init__(self, fn, args):
        self.fn, self.args = fn, args

    def __reduce__(self):
        return (self.fn, self.args)


hostile = {
    "subprocess.Popen": Evil(subprocess.Popen, (["touch", marker],)),
    "system": Evil(os.system, ("touch " + marker,)),
    "builtins.eval": Evil(eval, ("open(%r, 'w')" % marker,)),
}
for name, obj in hostile.items():
    bad = dict(ckpt)
    bad["callbacks"] = {"ModelCheckpoint": {"best": 1.0}, "Hook": obj}
    path = os.path.join(tmp, "hostile.ckpt")
    torch.save(bad, path)
    out = os.path.join(tmp, "hostile_%s.safetensors" % name.replace(".", "_"))
    rc, log = convert("--checkpoint", path, "--out", out, "--config", yaml)
    check(rc != 0 and name in log and "--allow-global" in log,
          f"checkpoint with {name} among its callbacks is refused naming it: " + log.strip()[-250:])
    check(not os.path.exists(out) and not os.path.exists(marker), f"{name}: no output, nothing ran")
    if name == "subprocess.Popen":
        rc, log = convert("--checkpoint", path, "--out", out, "--config", yaml,
                          "--allow-global", "subprocess.Popen")
        check(rc == 0 and os.path.exists(out) and not os.path.exists(marker),
              "--allow-global subprocess.Popen converts, keeping it inert (nothing ran): " + log.strip()[-200:])

if failures:
    print(f"{len(failures)} check(s) failed")
    sys.exit(1)
print("all checks passed")
