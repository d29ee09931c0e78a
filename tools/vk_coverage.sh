#!/usr/bin/env bash
# The coverage table of the Vulkan device matrix: for each ctest row (lavapipe, swiftshader,
# gpu_profile, features_off) which kernels/*.comp shaders its test programs dispatched and which
# engine paths they took (direct or staged uploads and readbacks, memory types, queue
# families), from the build/coverage/<row>.jsonl files the test programs append to
# (engine/coverage.h, tests/CMakeLists.txt).
#   tools/vk_coverage.sh [BUILD]            the table from the last ctest runs' logs
#   tools/vk_coverage.sh [BUILD] --fresh    clears the logs and runs `ctest -L vulkan` first
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build}
if [[ "${2:-}" == --fresh ]]; then
  rm -f "$build"/coverage/*.jsonl
  ctest --test-dir "$build" -L vulkan -j"$(nproc)" >/dev/null || echo "vk_coverage: some Vulkan tests failed (ctest --test-dir $build -L vulkan)" >&2
fi
exec python3 - "$build/coverage" kernels <<'PY'
import glob, json, os, sys

cov_dir, kernels = sys.argv[1], sys.argv[2]
rows = ["lavapipe", "swiftshader", "gpu_profile", "features_off"]
data = {}
for r in rows:
    path = os.path.join(cov_dir, r + ".jsonl")
    if not os.path.exists(path):
        continue
    agg = {"shaders": set(), "memory": set(), "queues": set(), "profiles": set(),
           "direct_uploads": 0, "staged_uploads": 0, "direct_readbacks": 0, "staged_readbacks": 0}
    with open(path) as f:
        for line in f:
            j = json.loads(line)
            for k in ("shaders", "memory", "queues", "profiles"):
                agg[k] |= set(j[k])
            for k in ("direct_uploads", "staged_uploads", "direct_readbacks", "staged_readbacks"):
                agg[k] += j[k]
    data[r] = agg
if not data:
    sys.exit(f"vk_coverage: no logs in {cov_dir}; run ctest -L vulkan first (or pass --fresh)")
present = [r for r in rows if r in data]
sources = sorted(os.path.splitext(os.path.basename(p))[0] for p in glob.glob(os.path.join(kernels, "*.comp")))
ran = set().union(*(d["shaders"] for d in data.values()))
# Pipeline names are a source's stem or stem + variant suffix (matmul_lp_f16w, conv2d_lp_v4).
names = sorted(ran | set(sources))
print("| shader | " + " | ".join(present) + " |")
print("|---|" + "---|" * len(present))
for n in names:
    print(f"| {n} | " + " | ".join("yes" if n in data[r]["shaders"] else "-" for r in present) + " |")
never = [s for s in sources if not any(n == s or n.startswith(s + "_") for n in ran)]
print("\nshaders (kernels/*.comp) no row ran: " + (", ".join(never) if never else "none"))
print("\n| engine path | " + " | ".join(present) + " |")
print("|---|" + "---|" * len(present))
for k in ("direct_uploads", "staged_uploads", "direct_readbacks", "staged_readbacks"):
    print(f"| {k.replace('_', ' ')} | " + " | ".join(str(data[r][k]) for r in present) + " |")
for k in ("memory", "queues", "profiles"):
    print(f"| {k} | " + " | ".join("<br>".join(sorted(data[r][k])) or "-" for r in present) + " |")
PY
