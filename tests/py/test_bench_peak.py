"""The bench's peaks bound its rows: a short kernel bench (`haptic_bench --quick
--images 1`, the first matmuls, attention, layernorm and LBS at one image's shapes) on the
Vulkan device and the CPU path must exit 0 with no row above 100 % of its device's peak, the
CPU probe must reach what its core can issue (at least 0.75 FMA vectors per cycle and thread
at its measured clock: every x86 core with FMA issues one or two per cycle; the old probe,
which spilled its accumulators, reached 0.4), and both peaks are measured before and after the
rows. Then the same bench with the peaks scaled down (HAPTIC_BENCH_PEAK_SCALE) must print FAIL
rows and exit 3, so a row above its peak cannot pass silently."""
import json
import os
import subprocess
import sys
import tempfile

BIN = os.environ.get("HAPTIC_BENCH_BIN")
if not BIN or not os.path.exists(BIN):
    print("SKIP: HAPTIC_BENCH_BIN is not set (bench/haptic_bench is not built)")
    sys.exit(77)

work = tempfile.mkdtemp(prefix="haptic_bench_peak_")
failures = []


def check(ok, what):
    if not ok:
        failures.append(what)
        print("FAILED:", what)


def bench(json_path, extra_env=None, extra_args=()):
    env = dict(os.environ)
    env.update(extra_env or {})
    args = [BIN, "--quick", "--images", "1", "--repeats", "1", "--skip-e2e", "--skip-detector",
            "--json", json_path, *extra_args]
    p = subprocess.run(args, capture_output=True, text=True, env=env, timeout=900)
    print(p.stdout)
    if p.stderr:
        print(p.stderr, file=sys.stderr)
    with open(json_path) as f:
        lines = [json.loads(line) for line in f if line.strip()]
    return p, lines


p, lines = bench(os.path.join(work, "bench.jsonl"))
check(p.returncode == 0, f"the bench exits 0 (got {p.returncode})")
check("FAIL" not in p.stdout, "no FAIL row")
peaks = [j for j in lines if j["kind"] == "peak"]
for backend in ("cpu", "vulkan"):
    whens = sorted(j["when"] for j in peaks if j["backend"] == backend)
    check(whens == ["after", "before"], f"{backend} peak measured before and after the rows: {whens}")
for j in peaks:
    check(j["gflops"] > 0, f"{j['backend']} peak {j['when']} is positive")
    if j["backend"] == "cpu":
        check(j["lanes"] in (4, 8, 16), f"cpu probe's SIMD width {j['lanes']} is one of 4, 8, 16")
        check(j["threads"] >= 1, f"cpu probe's threads {j['threads']}")
        # Every x86 core runs both clock chains at its clock (cpu_peak.cpp); 0 says they disagreed.
        check(0.3 < j["add_chain_ghz"] < 7 or j["ghz"] == 0,
              f"cpu probe's add chain reads {j['add_chain_ghz']:.2f} GHz, a real clock (or none is claimed)")
        if j["ghz"] == 0:
            print(f"note: clock unknown here (add {j['add_chain_ghz']:.2f} GHz, multiply "
                  f"{j['mul_chain_ghz']:.2f} GHz disagree): FMA/cycle not checked")
        else:
            check(0.3 < j["ghz"] < 7, f"cpu probe's clock {j['ghz']:.2f} GHz")
            check(j["fma_per_cycle_per_thread"] >= 0.75,
                  f"cpu probe issues {j['fma_per_cycle_per_thread']:.2f} FMA/cycle/thread (>= 0.75)")
rows = [j for j in lines if j["kind"] == "kernel" and j.get("gflops")]
check(len(rows) >= 4, f"at least 4 rows with a rate (got {len(rows)})")
for j in rows:
    check(j["gflops"] <= j["device_peak_gflops"] and not j["above_peak"],
          f"{j['op']} on {j['device']}: {j['gflops']:.2f} GFLOP/s within its peak {j['device_peak_gflops']:.2f}")

# The failing row: peaks scaled to a millionth, one cheap row.
p, lines = bench(os.path.join(work, "scaled.jsonl"), {"HAPTIC_BENCH_PEAK_SCALE": "1e-6"},
                 ["--filter", "lbs"])
check(p.returncode == 3, f"a row above its peak makes the bench exit 3 (got {p.returncode})")
check("FAIL: vulkan above its peak" in p.stdout and "FAIL: cpu above its peak" in p.stdout,
      "the rows above their peaks say FAIL")
check(any(j["kind"] == "kernel" and j["above_peak"] for j in lines), "the JSON marks them above_peak")

if failures:
    print(f"{len(failures)} check(s) failed")
    sys.exit(1)
print("ok")
