"""Hostile pickles, checkpoints and hand models fed to `haptic convert` and `haptic mano`
(issue 8): each must be refused with a clear error naming the problem, a non-zero exit that is
not a signal, no output file, within a 2 GB address-space limit, and nothing executed: every
payload that could run would create a marker file, and no marker may ever exist.
Prints the table: case, command, exit code, first error line."""
import io
import os
import pickle
import resource
import struct
import subprocess
import sys
import tempfile
import zipfile

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import make_mano_pkl  # noqa: E402

BIN = os.environ.get("HAPTIC_BIN")
if not BIN or not os.path.exists(BIN):
    print("SKIP: HAPTIC_BIN is not set (the haptic program is not built)")
    sys.exit(77)

WORK = tempfile.mkdtemp(prefix="haptic_hostile_")
MARKERS = []
LIMIT = 2 << 30


def marker(name):
    p = os.path.join(WORK, "MARKER_" + name)
    MARKERS.append(p)
    return p


# --- pickle building blocks (raw opcodes, so nothing here ever imports what it names)
def glob(module, name):
    return b"c" + module.encode() + b"\n" + name.encode() + b"\n"


def sbu(s):  # SHORT_BINUNICODE
    b = s.encode()
    return b"\x8c" + bytes([len(b)]) + b


def binu(s):  # BINUNICODE
    b = s.encode()
    return b"X" + struct.pack("<I", len(b)) + b


def call(module, name, *str_args):
    return glob(module, name) + b"(" + b"".join(binu(a) for a in str_args) + b"tR"


def dict_of(key, value_ops):
    return b"}" + binu(key) + value_ops + b"s"


P2 = b"\x80\x02"
STOP = b"."


def sd_pickle(value_ops):
    """{'state_dict': {'w': <value>}} in protocol 2."""
    return P2 + b"}" + binu("state_dict") + dict_of("w", value_ops) + b"s" + STOP


def rebuild(storage_ops, offset=0, size=(4,), stride=(1,)):
    def tup(xs):
        return b"(" + b"".join(b"J" + struct.pack("<i", x) if abs(x) < 2**31 else b"\x8a\x08" + struct.pack("<q", x)
                               for x in xs) + b"t"
    return (glob("torch._utils", "_rebuild_tensor_v2") + b"(" + storage_ops +
            (b"J" + struct.pack("<i", offset) if abs(offset) < 2**31 else b"\x8a\x08" + struct.pack("<q", offset)) +
            tup(size) + tup(stride) + b"\x89" + glob("collections", "OrderedDict") + b")R" + b"tR")


def storage_pid(key="0", numel=4, stype="FloatStorage"):
    n = b"J" + struct.pack("<i", numel) if numel < 2**31 else b"\x8a\x08" + struct.pack("<q", numel)
    return b"(" + binu("storage") + glob("torch", stype) + binu(key) + binu("cpu") + n + b"tQ"


def ckpt_zip(pkl, storages=None, byteorder=b"little"):
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_STORED) as z:
        z.writestr("archive/data.pkl", pkl)
        z.writestr("archive/byteorder", byteorder)
        for k, v in (storages or {"0": b"\0" * 16}).items():
            z.writestr("archive/data/" + k, v)
    return buf.getvalue()


class Reduce:
    """An object that pickles as a call of fn(*args); pickling never calls it."""

    def __init__(self, fn, args):
        self.fn, self.args = fn, args

    def __reduce__(self):
        return (self.fn, self.args)


def real_pickle(obj, protocol):
    return pickle.dumps({"state_dict": {"w": obj}}, protocol=protocol)


def forge_member_size(zbytes, member, new_size):
    """Rewrites the uncompressed and compressed sizes of `member` in its local header and the
    central directory, as a forged archive would."""
    b = bytearray(zbytes)
    name = member.encode()
    i = b.find(b"PK\x03\x04")
    while i >= 0:
        nlen, = struct.unpack_from("<H", b, i + 26)
        if b[i + 30:i + 30 + nlen] == name:
            struct.pack_into("<II", b, i + 18, new_size, new_size)
        i = b.find(b"PK\x03\x04", i + 4)
    i = b.find(b"PK\x01\x02")
    while i >= 0:
        nlen, = struct.unpack_from("<H", b, i + 28)
        if b[i + 46:i + 46 + nlen] == name:
            struct.pack_into("<II", b, i + 20, new_size, new_size)
        i = b.find(b"PK\x01\x02", i + 4)
    return bytes(b)


def tiny_mano():
    rng = np.random.default_rng(5)
    V, J, nb = 6, 3, 2
    w = rng.random((V, J)) + 0.1
    jr = rng.random((J, V)) + 0.1
    return {
        "v_template": rng.normal(size=(V, 3)), "shapedirs": rng.normal(size=(V, 3, nb)) * 0.01,
        "posedirs": rng.normal(size=(9 * (J - 1), V * 3)) * 0.01,
        "J_regressor": jr / jr.sum(1, keepdims=True), "lbs_weights": w / w.sum(1, keepdims=True),
        "parents": np.array([-1, 0, 1]), "faces_tensor": np.array([[0, 1, 2], [3, 4, 5]]),
    }


def mano_pkl(mutate):
    d = make_mano_pkl.mano_dict(tiny_mano())
    mutate(d)
    return make_mano_pkl.dumps(d)


def small_int(x):
    return b"J" + struct.pack("<i", x) if abs(x) < 2**31 else b"\x8a\x08" + struct.pack("<q", x)


def nd_ops(shape, data, descr="f8"):
    """numpy's pickle of an array, with whatever shape and data are given."""
    dtype = (glob("numpy", "dtype") + b"(" + binu(descr) + b"K\x00K\x01tR" +
             b"(K\x03" + binu("<") + b"NNNJ\xff\xff\xff\xffJ\xff\xff\xff\xffK\x00tb")
    shape_ops = b"(" + b"".join(small_int(x) for x in shape) + b"t"
    return (glob("numpy.core.multiarray", "_reconstruct") + glob("numpy", "ndarray") + b"K\x00\x85U\x01b\x87R" +
            b"(K\x01" + shape_ops + dtype + b"\x89T" + struct.pack("<i", len(data)) + data + b"tb")


def py2_mano_with(key, value_ops):
    """A protocol-2 MANO-like dict whose `key` is the raw opcodes given."""
    return P2 + b"}" + binu(key) + value_ops + b"s" + STOP


# --- the cases: (name, kind, bytes, what the error must mention)
cases = []


def ckpt(name, data, expect):
    cases.append((name, "convert", data, expect))


def mano(name, data, expect):
    cases.append((name, "mano", data, expect))


m = marker("os_system")
ckpt("REDUCE os.system", ckpt_zip(sd_pickle(call("os", "system", "touch " + m))), "os.system")
m = marker("posix_system")
ckpt("REDUCE posix.system (pickle's spelling)", ckpt_zip(real_pickle(Reduce(os.system, ("touch " + m,)), 2)),
     "posix.system")
m = marker("eval")
ckpt("REDUCE builtins.eval", ckpt_zip(sd_pickle(call("builtins", "eval", f"open({m!r},'w')"))), "builtins.eval")
m = marker("exec")
ckpt("REDUCE builtins.exec (protocol 4)", ckpt_zip(real_pickle(Reduce(exec, (f"open({m!r},'w')",)), 4)),
     "builtins.exec")
m = marker("py2_eval")
ckpt("REDUCE __builtin__.eval (Python 2 name)", ckpt_zip(sd_pickle(call("__builtin__", "eval", f"open({m!r},'w')"))),
     "builtins.eval")
m = marker("popen")
ckpt("REDUCE subprocess.Popen", ckpt_zip(real_pickle(Reduce(subprocess.Popen, (["touch", m],)), 2)),
     "subprocess.Popen")
m = marker("commands")
ckpt("REDUCE commands.getoutput (-> subprocess)", ckpt_zip(sd_pickle(call("commands", "getoutput", "touch " + m))),
     "subprocess.getoutput")
m = marker("stack_global")
ckpt("STACK_GLOBAL os.system (protocol 4)",
     ckpt_zip(b"\x80\x04" + b"}" + binu("state_dict") + sbu("os") + sbu("system") + b"\x93" + sbu("touch " + m) +
              b"\x85R" + b"s" + STOP), "os.system")
m = marker("inst")
ckpt("INST os.system (protocol 0)", ckpt_zip(b"(S'touch " + m.encode() + b"'\nios\nsystem\n."), "os.system")
ckpt("GLOBAL of an arbitrary module", ckpt_zip(sd_pickle(glob("haptic_evil_module", "payload"))),
     "haptic_evil_module.payload")
m = marker("nested")
ckpt("allowed OrderedDict wrapping os.system", ckpt_zip(
    sd_pickle(glob("collections", "OrderedDict") + b"(" + call("os", "system", "touch " + m) + b"tR")), "os.system")
ckpt("_rebuild_tensor_v2 with a string for its storage",
     ckpt_zip(sd_pickle(glob("torch._utils", "_rebuild_tensor_v2") + b"(" + binu("not a storage") +
                        b"K\x00(K\x04t(K\x01t\x89" + glob("collections", "OrderedDict") + b")RtR")),
     "_rebuild_tensor_v2 arguments")
ckpt("BUILD on a list", ckpt_zip(P2 + b"]" + b"}" + b"b" + STOP), "BUILD on a list")
ckpt("BUILD on None", ckpt_zip(P2 + b"N" + b"}" + b"b" + STOP), "BUILD on a None")
ckpt("memo reference out of range (BINGET)", ckpt_zip(P2 + b"}q\x00h\x07" + STOP), "memo entry 7")
ckpt("memo reference out of range (LONG_BINGET)", ckpt_zip(P2 + b"}j\xff\xff\xff\x7f" + STOP), "memo entry")
ckpt("recursive list", ckpt_zip(P2 + b"]q\x00h\x00a" + STOP), "recursive")
ckpt("recursive state_dict", ckpt_zip(P2 + b"}q\x00X\x0a\x00\x00\x00state_dicth\x00s" + STOP), "recursive")
ckpt("nesting 100000 deep", ckpt_zip(P2 + b"]" * 100000 + b"a" * 99999 + STOP), "deeper")
ckpt("BINUNICODE8 of 2^62 bytes", ckpt_zip(b"\x80\x04\x8d" + struct.pack("<Q", 2**62) + b"x" + STOP),
     "runs past the end")
ckpt("storage of 2^62 elements", ckpt_zip(sd_pickle(rebuild(storage_pid(numel=2**62), size=(1000,)))), "storage")
ckpt("view of 2^40 x 2^40 elements (stride 0)",
     ckpt_zip(sd_pickle(rebuild(storage_pid(), size=(2**40, 2**40), stride=(0, 0)))), "view")
ckpt("storage offset past the end", ckpt_zip(sd_pickle(rebuild(storage_pid(), offset=1000))), "offset 1000")
ckpt("storage offset near 2^63", ckpt_zip(sd_pickle(rebuild(storage_pid(), offset=2**62, size=(4,), stride=(2**61,)))),
     "implausibly large")
ckpt("storage member missing", ckpt_zip(sd_pickle(rebuild(storage_pid(key="9"))), {"0": b"\0" * 16}), "missing")
good = ckpt_zip(sd_pickle(rebuild(storage_pid())))
ckpt("truncated zip (half)", good[:len(good) // 2], "zip")
ckpt("truncated zip (no central directory)", good[:-22], "zip")
ckpt("member larger than the file", forge_member_size(good, "archive/data.pkl", 0x7fffff00), "larger than the file")
ckpt("big-endian storages", ckpt_zip(sd_pickle(rebuild(storage_pid())), byteorder=b"big"), "big-endian")

m = marker("mano_os_system")
mano("MANO pickle: REDUCE os.system", mano_pkl(lambda d: d.__setitem__("J", Reduce(os.system, ("touch " + m,)))),
     "posix.system")
m = marker("mano_popen")
mano("MANO pickle: subprocess.Popen", py2_mano_with("v_template", call("subprocess", "Popen", "touch", m)),
     "subprocess.Popen")
mano("MANO pickle: _reconstruct of a non-ndarray class",
     py2_mano_with("v_template", glob("numpy.core.multiarray", "_reconstruct") + glob("builtins", "set") +
                   b"K\x00\x85U\x01b\x87R"), "numpy.ndarray")
mano("MANO pickle: persistent id", py2_mano_with("v_template", binu("x") + b"Q"), "persistent")
mano("MANO pickle: csc_matrix of 10^9 x 10^9",
     mano_pkl(lambda d: d["J_regressor"].__dict__.__setitem__("_shape", (10**9, 10**9))), "J_regressor")
mano("MANO pickle: array of shape (2^62, 4) with no data", py2_mano_with("v_template", nd_ops((2**62, 4), b"")),
     "v_template")
mano("MANO pickle: array of shape (2^61, 8) (element count wraps to 0)",
     py2_mano_with("v_template", nd_ops((2**61, 8), b"")), "v_template")
def select_chain(d):
    prev = make_mano_pkl.ch(np.arange(4.0))
    for _ in range(40):
        o = make_mano_pkl.Select()
        o.__dict__.update({"a": prev, "idxs": prev, "preferred_shape": (4,)})
        prev = o
    d["v_template"] = prev


mano("MANO pickle: 40 Selects each sharing its source twice (2^40 paths)", mano_pkl(select_chain), "nested")
mano("MANO pickle: truncated", mano_pkl(lambda d: None)[:3000], "past the end")
mano("MANO pickle: recursive dict", P2 + b"}q\x00X\x01\x00\x00\x00fh\x00s" + STOP, "recursive")


def run(kind, path, out):
    if kind == "convert":
        cmd = [BIN, "convert", "--checkpoint", path, "--out", out]
    else:
        cmd = [BIN, "mano", "--mano", path, "--inputs", INPUTS, "--out", out, "--backend", "cpu"]

    def limit():
        resource.setrlimit(resource.RLIMIT_AS, (LIMIT, LIMIT))
    p = subprocess.run(cmd, cwd=WORK, capture_output=True, text=True, preexec_fn=limit, timeout=120)
    return cmd, p


INPUTS = os.path.join(WORK, "inputs.npz")
eye = np.tile(np.eye(3, dtype=np.float32), (2, 1, 1, 1))
np.savez(INPUTS, global_orient=eye, hand_pose=np.tile(np.eye(3, dtype=np.float32), (2, 2, 1, 1)),
         betas=np.zeros((2, 2), np.float32))

failures = []
# The control: a valid tiny hand model passes under the same limit, so refusals below are the
# files' doing, not the limit's.
ctrl = os.path.join(WORK, "control.pkl")
with open(ctrl, "wb") as f:
    f.write(mano_pkl(lambda d: None))
cmd, p = run("mano", ctrl, os.path.join(WORK, "control_out.npz"))
if p.returncode != 0 or not os.path.exists(os.path.join(WORK, "control_out.npz")):
    failures.append(f"control (valid MANO pickle) failed: rc {p.returncode}: {p.stderr.strip()[:300]}")

rows = []
for i, (name, kind, data, expect) in enumerate(cases):
    path = os.path.join(WORK, f"case{i:02d}" + (".ckpt" if kind == "convert" else ".pkl"))
    with open(path, "wb") as f:
        f.write(data)
    out = os.path.join(WORK, f"case{i:02d}_out" + (".safetensors" if kind == "convert" else ".npz"))
    cmd, p = run(kind, path, out)
    err = [ln for ln in p.stderr.splitlines() if "error" in ln]
    first = err[0] if err else (p.stderr.strip().splitlines() or [""])[0]
    rows.append((name, kind, p.returncode, first))
    problems = []
    if p.returncode <= 0:
        problems.append("exit code %d (%s)" % (p.returncode, "a signal" if p.returncode < 0 else "success"))
    if p.returncode > 128:
        problems.append(f"exit code {p.returncode} looks like a signal")
    if "haptic: error:" not in p.stderr:
        problems.append("no 'haptic: error:' line")
    if expect.lower() not in p.stderr.lower():
        problems.append(f"the error does not mention {expect!r}")
    if os.path.exists(out) or any(n.startswith(os.path.basename(out) + ".tmp") for n in os.listdir(WORK)):
        problems.append("an output file was written")
    if problems:
        failures.append(f"{name}: " + "; ".join(problems) + f"\n    stderr: {p.stderr.strip()[:400]}")

w = max(len(r[0]) for r in rows)
print(f"{'case':<{w}}  {'command':<8} {'exit':>4}  first error line")
for name, kind, rc, first in rows:
    print(f"{name:<{w}}  {kind:<8} {rc:>4}  {first[:160]}")
executed = [m for m in MARKERS if os.path.exists(m)]
if executed:
    failures.append("PAYLOAD EXECUTED: " + ", ".join(executed))
print(f"{len(cases)} hostile files, {len(MARKERS)} with an executable payload; markers present: {len(executed)}")
if len(cases) < 20:
    failures.append(f"only {len(cases)} cases")
if failures:
    print("FAILED:\n  " + "\n  ".join(failures))
    sys.exit(1)
print("all refused")
