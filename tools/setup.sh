#!/usr/bin/env bash
# Installs the Debian packages haptic-vk needs (only those missing), installs the independent
# TFLite runner the detector tests compare against, builds haptic-vk in ./build (portable: see
# HAPTIC_NATIVE in CMakeLists.txt), and fetches the MediaPipe Hands models into the user's cache
# with the program itself (`haptic models fetch`, as an installed program does).
set -euo pipefail
cd "$(dirname "$0")/.."
mapfile -t pkgs < <(grep -v '^#' tools/packages.txt | sed '/^$/d')
missing=()
for p in "${pkgs[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" && continue
  # npm may come inside another packaging of nodejs (NodeSource's nodejs Provides and Conflicts
  # with Debian's npm): an npm already on PATH is used as it is rather than replaced.
  [[ "$p" == npm ]] && command -v npm >/dev/null && continue
  missing+=("$p")
done
if ((${#missing[@]})); then
  sudo=""; [[ $(id -u) -ne 0 ]] && sudo="sudo"
  $sudo apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi
tools/setup_tflite_runner.sh
# The portable build, the one the package ships (HAPTIC_NATIVE=ON is for local builds only), with
# the C++ API as the shared library that `cmake --install` and the package carry.
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release -DHAPTIC_NATIVE=OFF -DHAPTIC_API_SHARED=ON >/dev/null
cmake --build build -j"$(nproc)"
build/host/haptic models fetch
