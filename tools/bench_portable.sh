#!/usr/bin/env bash
# The portable build (HAPTIC_NATIVE=OFF: what the package and CI build; the CPU kernels pick
# their instruction set at run time) against a native one (-march=native everywhere), on the
# same CPU end-to-end bench, run alternately so both see the same machine load.
#   tools/bench_portable.sh [rounds]     env: MODEL=small|released (default small),
#   PORTABLE_BUILD=dir / NATIVE_BUILD=dir: existing build folders of that kind to use instead
#   of build-bench-portable / build-bench-native (haptic_bench is brought up to date there).
# Prints frames/s per round and variant, the medians and portable / native.
set -euo pipefail
cd "$(dirname "$0")/.."
rounds=${1:-3}
model=${MODEL:-small}
launcher=()
command -v ccache >/dev/null && launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache)
declare -A dir=([portable]=${PORTABLE_BUILD:-build-bench-portable} [native]=${NATIVE_BUILD:-build-bench-native})
for v in portable native; do
  opt=OFF
  [[ $v == native ]] && opt=ON
  if [[ ! -f "${dir[$v]}/CMakeCache.txt" ]]; then
    cmake -S . -B "${dir[$v]}" -G Ninja -DCMAKE_BUILD_TYPE=Release -DHAPTIC_NATIVE=$opt \
          -DHAPTIC_BUILD_HOST=OFF -DHAPTIC_BUILD_TESTS=OFF "${launcher[@]}" >/dev/null
  fi
  if ! grep -q "^HAPTIC_NATIVE:BOOL=$opt\$" "${dir[$v]}/CMakeCache.txt"; then
    echo "${dir[$v]} is not a HAPTIC_NATIVE=$opt build" >&2
    exit 1
  fi
  cmake --build "${dir[$v]}" --target haptic_bench -j"$(nproc)" >/dev/null
done
args=(--skip-kernels --skip-vulkan-e2e --skip-torch --skip-detector --model "$model"
      --linearity-windows 0 --e2e-windows "${E2E_WINDOWS:-2}")
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
echo "cpu: $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2- | sed 's/^ //'), $(nproc) cores;" \
     "load average before: $(cut -d' ' -f1-3 /proc/loadavg)"
for r in $(seq "$rounds"); do
  for v in portable native; do
    # The whole run's CPU seconds too (user + sys): on a shared machine they vary much less
    # than the wall time (same work; other people's load mostly shows as waiting).
    TIMEFORMAT="%U %S"
    { time nice "${dir[$v]}/bench/haptic_bench" "${args[@]}" --json "$out/$v.$r.json" >"$out/$v.$r.txt" ; } 2>"$out/$v.$r.time"
    echo "round $r $v: $(grep -m1 ' on cpu' "$out/$v.$r.txt" | sed 's/^cpu on //'), cpu $(cat "$out/$v.$r.time") s"
  done
done
echo "load average after: $(cut -d' ' -f1-3 /proc/loadavg)"
python3 - "$out" "$rounds" <<'PY'
import json, statistics, sys
out, rounds = sys.argv[1], int(sys.argv[2])
fps = {}  # (variant, frames) -> [fps per round]
for v in ("portable", "native"):
    for r in range(1, rounds + 1):
        for line in open(f"{out}/{v}.{r}.json"):
            j = json.loads(line)
            if j.get("kind") == "e2e" and j.get("backend") == "cpu":
                fps.setdefault((v, j["frames"]), []).append(j["fps"])
for frames in sorted({f for _, f in fps}):
    p, n = fps.get(("portable", frames), []), fps.get(("native", frames), [])
    if not p or not n:
        continue
    mp, mn = statistics.median(p), statistics.median(n)
    print(f"cpu e2e {frames:4d} frames: portable {' '.join(f'{x:.3f}' for x in p)}  "
          f"native {' '.join(f'{x:.3f}' for x in n)} frames/s; medians {mp:.3f} / {mn:.3f} "
          f"= {mp / mn:.3f}")
cpu = {v: [sum(map(float, open(f"{out}/{v}.{r}.time").read().split()[-2:])) for r in range(1, rounds + 1)]
       for v in ("portable", "native")}
mp, mn = statistics.median(cpu["portable"]), statistics.median(cpu["native"])
print(f"whole run, CPU seconds (user + sys): portable {' '.join(f'{x:.1f}' for x in cpu['portable'])}  "
      f"native {' '.join(f'{x:.1f}' for x in cpu['native'])}; medians {mp:.1f} / {mn:.1f} = {mp / mn:.3f}")
PY
