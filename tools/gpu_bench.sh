#!/usr/bin/env bash
# Issue 7's GPU check as one prepared call for a lent NVIDIA machine (the `device` tool). That
# machine has the driver, CUDA PyTorch and CMake, but no network and none of our Debian build
# dependencies. So the bench is built here and travels with the libraries it needs, the Vulkan
# loader among them.
#
#   tools/gpu_bench.sh pack [BUILD]   here, after building (default build folder: build). Fills
#                                     .gpubench/pack.tar.xz (kept out of git through
#                                     .git/info/exclude; HAPTIC_MODELS: the detector models).
#   tools/gpu_bench.sh run            there, in one device call:
#       run(command="tools/gpu_bench.sh run", carry=[".gpubench"], timeout_s=540)
#
# The run writes into $OUT: gpu.txt (nvidia-smi, the libraries taken from the pack), tests.txt
# (every Vulkan kernel against the CPU reference on the GPU, the detector graphs against the CPU
# executor), bench.txt and
# bench.json. bench.json holds the kernel table and the released model end to end on the GPU,
# fp32 and fp16 weights, with the CUDA PyTorch baseline in float32, float16 and bfloat16 from
# the same run. HAPTIC_GPU_BENCH_ARGS adds arguments to the bench, e.g. --skip-kernels.
set -euo pipefail
here="$(cd "$(dirname "$0")/.." && pwd)"
pack="$here/.gpubench"

case "${1:-}" in
pack)
  build="${2:-$here/build}"
  bin="$build/bench/haptic_bench"
  [ -x "$bin" ] || { echo "gpu_bench: $bin not built (cmake --build $build --target haptic_bench)" >&2; exit 1; }
  # The kernels' tests travel too, so the run checks every kernel on the GPU (the matrix-unit
  # matmul and the detector's tiled convolutions included, which no CPU device runs) before its
  # timings are read; the detector graphs' test and bench rows need the four MediaPipe models.
  tests=("$build/tests/test_ops_vk" "$build/tests/test_conv_vk" "$build/tests/test_graph_vk")
  for t in "${tests[@]}"; do [ -x "$t" ] || { echo "gpu_bench: $t not built" >&2; exit 1; }; done
  rm -rf "$pack" && mkdir -p "$pack/lib" "$pack/models"
  cp "$bin" "${tests[@]}" "$pack/"
  for t in haptic_bench test_ops_vk test_conv_vk test_graph_vk; do strip "$pack/$t" 2>/dev/null || true; done
  models="${HAPTIC_MODELS:-${XDG_CACHE_HOME:-$HOME/.cache}/haptic-vk/models}"
  cp "$models"/*.tflite "$pack/models/" 2>/dev/null ||
    echo "gpu_bench: no detector models in $models (haptic models fetch): the detector rows will skip" >&2
  # Every library but glibc's own and the C++ runtime, which the machine has in newer versions.
  ldd "$bin" "${tests[@]}" | awk '/=> \// {print $3}' | sort -u | while read -r lib; do
    case "$(basename "$lib")" in
      libc.so.*|libm.so.*|libpthread.so.*|libdl.so.*|librt.so.*|ld-linux*|libstdc++.so.*|libgcc_s.so.*) ;;
      *) cp -L "$lib" "$pack/lib/" ;;
    esac
  done
  # volk opens the loader at run time, so ldd does not list it.
  cp -L "$(ldconfig -p | awk '/libvulkan.so.1 .*x86-64/ {print $NF; exit}')" "$pack/lib/"
  grep -qx '/.gpubench/' "$here/.git/info/exclude" 2>/dev/null || echo '/.gpubench/' >>"$here/.git/info/exclude"
  # What travels to the device is limited to 64 MiB with the working tree (OpenBLAS alone is
  # 35 MB): the pack travels as one xz archive (~17 MB) that `run` unpacks.
  (cd "$pack" && tar -cf - lib models haptic_bench test_*_vk | xz -T0 -6 >pack.tar.xz.part &&
   mv pack.tar.xz.part pack.tar.xz && rm -rf lib models haptic_bench test_*_vk)
  du -sh "$pack"
  ;;
run)
  if [ -f "$pack/pack.tar.xz" ]; then
    if command -v xz >/dev/null; then (cd "$pack" && xz -dc pack.tar.xz | tar -xf -)
    else python3 -c 'import sys, tarfile; tarfile.open(sys.argv[1]).extractall(sys.argv[2])' "$pack/pack.tar.xz" "$pack"
    fi
  fi
  [ -x "$pack/haptic_bench" ] || { echo "gpu_bench: no $pack/haptic_bench (run 'tools/gpu_bench.sh pack' here and carry .gpubench)" >&2; exit 1; }
  out="${OUT:-$pack/out}"
  mkdir -p "$out"
  icd=/usr/local/nvidia/share/vulkan/icd.d/nvidia_icd.json
  if [ -f "$icd" ] && ! ls /usr/share/vulkan/icd.d/nvidia* /etc/vulkan/icd.d/nvidia* >/dev/null 2>&1; then
    export VK_DRIVER_FILES="$icd"
  fi
  # Our copies only where the machine lacks the library, so the torch child keeps its own.
  rm -rf "$pack/ld" && mkdir -p "$pack/ld"
  for lib in "$pack"/lib/*; do
    ldconfig -p | grep -q "[[:space:]]$(basename "$lib") " || ln -sf "$lib" "$pack/ld/"
  done
  export LD_LIBRARY_PATH="$pack/ld${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}"
  { nvidia-smi || true; ls "$pack/ld"; } >"$out/gpu.txt" 2>&1
  set -o pipefail
  export HAPTIC_MODELS="$pack/models"
  for t in test_ops_vk test_conv_vk test_graph_vk; do
    echo "== $t" >>"$out/tests.txt"
    HAPTIC_VK_VALIDATE=0 "$pack/$t" 2>&1 | tail -n 60 >>"$out/tests.txt" || echo "gpu_bench: $t FAILED (see tests.txt)"
  done
  # shellcheck disable=SC2086
  "$pack/haptic_bench" --images 16 --repeats 5 --e2e-windows 4 --torch-device cuda \
    --detector-models "$pack/models" \
    --python "$(command -v python3)" --torch-script "$here/bench/torch_baseline.py" \
    --json "$out/bench.json" ${HAPTIC_GPU_BENCH_ARGS:-} 2>&1 | tee "$out/bench.txt"
  ;;
*)
  sed -n '2,16p' "$0"
  exit 2
  ;;
esac
