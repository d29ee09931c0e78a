"""`haptic devices` shows the kernel self-check: per family the variant a run uses and
how each tried variant did against the CPU reference; with a variant forced to disagree
(HAPTIC_SELF_CHECK_FORCE_FAIL) the family falls back to its next variant, exactly one line on
stderr says so, and a family with no variant left makes the command fail with a clear error."""
import os
import subprocess
import sys

BIN = os.environ.get("HAPTIC_BIN")
if not BIN or not os.path.exists(BIN):
    print("SKIP: HAPTIC_BIN is not set (the haptic program is not built)")
    sys.exit(77)

failures = []


def check(ok, what):
    if not ok:
        failures.append(what)
        print("FAILED:", what)


def devices(force=None, extra_env=None):
    env = dict(os.environ)
    env.pop("HAPTIC_SELF_CHECK_FORCE_FAIL", None)
    if force:
        env["HAPTIC_SELF_CHECK_FORCE_FAIL"] = force
    env.update(extra_env or {})
    p = subprocess.run([BIN, "devices"], capture_output=True, text=True, env=env, timeout=600)
    print(f"--- haptic devices (force {force}, {extra_env}): exit {p.returncode}\n{p.stdout}{p.stderr}")
    return p


p = devices()
check(p.returncode == 0, "haptic devices exits 0")
check("kernel self-check on device" in p.stdout, "it prints the self-check")
fams = {}
for line in p.stdout.splitlines():
    for f in ("matmul f32", "matmul f16w", "attention", "layernorm", "conv"):
        if line.strip().startswith(f + ":"):
            fams[f] = line.strip()
check(len(fams) == 5, f"all five families shown: {sorted(fams)}")
check(all(" pass " in l and "FAIL" not in l for l in fams.values()), "every family passes unforced")
check("kernel self-check" not in p.stderr, "no fallback line unforced")
cpu = "matmul_lanes " in fams.get("matmul f32", "")
bad = "matmul_lanes" if cpu else "matmul_tiled"

p = devices(bad)
check(p.returncode == 0, "a fallback still exits 0")
lines = [l for l in p.stderr.splitlines() if "kernel self-check" in l]
check(len(lines) == 1, f"exactly one line says so: {lines}")
check(lines and bad in lines[0] and "using matmul_generic" in lines[0], "it names the failing and the used variant")
check(f"matmul f32: uses matmul_generic (ran matmul) | {bad} FAIL" in p.stdout,
      "devices shows the fallback and the shader that ran")

p = devices("layernorm_rows,layernorm")
check(p.returncode != 0, "no layernorm kernel left: the command fails")
check("no layernorm kernel agrees with the CPU reference" in p.stderr, "with an error that says why")

# The GPU profile (engine/device_profile.h): the device says so, and its self-check runs and
# uses the GPU's kernels, whatever the device is.
p = devices(extra_env={"HAPTIC_VK_PROFILE": "gpu"})
check(p.returncode == 0, "haptic devices under HAPTIC_VK_PROFILE=gpu exits 0")
check("profile: gpu (kernels shaped for a GPU)" in p.stdout, "each device shows the GPU profile")
check("device memory never mapped (staging)" in p.stdout, "the self-check ran with staging transfers")
for want in ("matmul f32: uses matmul_tiled (ran matmul_tiled)", "matmul f16w: uses matmul_tiled_f16w",
             "attention: uses attention_generic (ran attention)", "layernorm: uses layernorm (ran layernorm)",
             "conv: uses conv_tiled (ran conv2d_tiled", "mano: uses mano_skin (ran"):
    if "NV fp16 matmul used" in p.stdout and want.startswith("matmul f16w"):
        want = "matmul f16w: uses matmul_coop"
    check(want in p.stdout, f"under the GPU profile the self-check names {want!r}")
p = devices(extra_env={"HAPTIC_VK_DISABLE": "texel"})
check(p.returncode != 0 and "'texel' is not a feature" in p.stderr, "a misspelt feature is one clear error")

if failures:
    print(f"{len(failures)} check(s) failed")
    sys.exit(1)
print("ok")
