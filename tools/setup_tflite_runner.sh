#!/usr/bin/env bash
# Installs the independent TFLite runner that the detector tests compare the engine against:
# @tensorflow/tfjs-tflite 0.0.1-alpha.10 (Google's TFLite runtime + XNNPACK compiled to WASM) with
# @tensorflow/tfjs-core and tfjs-backend-cpu 4.9.0, from the npm registry with the ordinary npm
# client. tests/tflite_runner/package-lock.json pins every package with its integrity hash
# (`npm ci` refuses anything else). tests/tflite_runner/run_tflite.js is the program that uses it.
#
#   tools/setup_tflite_runner.sh [DIR]
#
# DIR: default $HAPTIC_TFLITE_RUNNER, else ${XDG_CACHE_HOME:-~/.cache}/haptic-vk/tflite-runner;
# DIR/node_modules is what run_tflite.js needs on NODE_PATH (tests/py/tflite_runner.py does that).
# Idempotent (a stamp holds the lockfile's SHA-256; a match means nothing to do) and atomic (it
# installs into a temporary sibling folder, then swaps it in).
set -euo pipefail
me="setup_tflite_runner.sh"
die() { echo "$me: error: $*" >&2; exit 1; }

src="$(cd "$(dirname "$0")/.." && pwd)/tests/tflite_runner"
[[ -f "$src/package-lock.json" ]] || die "$src/package-lock.json missing"
dir="${1:-${HAPTIC_TFLITE_RUNNER:-}}"
if [[ -z "$dir" ]]; then
  [[ -n "${XDG_CACHE_HOME:-}" || -n "${HOME:-}" ]] || die "neither HOME nor XDG_CACHE_HOME is set: give DIR"
  dir="${XDG_CACHE_HOME:-$HOME/.cache}/haptic-vk/tflite-runner"
fi
want=$(sha256sum "$src/package-lock.json" | cut -d' ' -f1)
wasm="node_modules/@tensorflow/tfjs-tflite/wasm/tflite_web_api_cc_simd.wasm"

if [[ -f "$dir/.installed" && "$(cat "$dir/.installed")" == "$want" && -f "$dir/$wasm" ]]; then
  echo "$me: the runner is installed in $dir"
  exit 0
fi
command -v node >/dev/null || die "node not found: install it (Debian: apt-get install nodejs npm, or tools/setup.sh)"
command -v npm >/dev/null || die "npm not found: install it (Debian: apt-get install npm, or tools/setup.sh)"

mkdir -p "$(dirname "$dir")" || die "cannot create $(dirname "$dir")"
tmp=$(mktemp -d "$dir.partial.XXXXXX")
old="$dir.old.$$"
trap 'rm -rf "$tmp" "$old"' EXIT
cp "$src/package.json" "$src/package-lock.json" "$tmp/"
echo "$me: npm ci in $dir (tfjs-tflite 0.0.1-alpha.10, tfjs-core/backend-cpu 4.9.0) ..."
if ! (cd "$tmp" && npm ci --no-audit --no-fund --loglevel=error >"$tmp/npm.log" 2>&1); then
  cat "$tmp/npm.log" >&2
  die "npm ci failed (network, registry, or a package whose integrity hash does not match the lockfile; npm's output is above)"
fi
[[ -f "$tmp/$wasm" ]] || die "npm ci finished but $wasm is missing"
echo "$want" > "$tmp/.installed"
rm -f "$tmp/npm.log"
chmod 755 "$tmp"
# Swap in: the old folder (if any) is moved aside first, so DIR is always either the old
# complete install or the new one.
[[ -e "$dir" ]] && mv "$dir" "$old"
mv "$tmp" "$dir"
echo "$me: the runner is installed in $dir"
