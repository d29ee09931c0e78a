#!/usr/bin/env bash
# Fetches the four MediaPipe Hands models (Apache-2.0) that `haptic detect` runs, from the npm
# package @mediapipe/hands with the ordinary npm client, and checks every SHA-256.
#
#   tools/fetch_models.sh [--check] [DIR]
#
# DIR: the folder to fill; default $HAPTIC_MODELS, else ${XDG_CACHE_HOME:-~/.cache}/haptic-vk/models
# (model/io/detector_models.cpp resolves the same folder). --check only verifies, fetching nothing.
# Idempotent: files already there with the right hash are kept and nothing is downloaded when all
# four are. Atomic: each model is written under a temporary name in DIR, checked, then renamed, so
# DIR never holds a half-written or unchecked model. Exit 0 = all four present and right.
set -euo pipefail

PKG_SPEC="@mediapipe/hands@0.4.1675469240"
PKG_TGZ="mediapipe-hands-0.4.1675469240.tgz"
PKG_SHA256="bdd5be939c60cbd72a49f4b6141407683cf2a67263598e1a44757d70b3dfcb8a"
# The two palm models are not package files: they are byte ranges [begin, end) of the packed
# asset file (offsets from the package's hands_solution_packed_assets_loader.js).
PACKED="hands_solution_packed_assets.data"
PACKED_BYTES=4326731
# name  sha256  bytes  source (file:<package file> or packed:<begin>:<end>)
# tests/test_detector_models.cpp checks that this table equals the one in the C++ helper.
MODELS="
palm_detection_full.tflite 2f25e740121983f68ffc05f99991d524dc0ea812134f6316a26125816941ee85 2341280 packed:11:2341291
palm_detection_lite.tflite e9a4aaddf90dda56a87235303cf00e4c2d3fb28725f68fd88772997dac905c18 1985440 packed:2341291:4326731
hand_landmark_full.tflite 8c026882c9ec059ce0f8e75266bee5a9a23c341a40e0000df755374d3d1b9b68 5478688 file:hand_landmark_full.tflite
hand_landmark_lite.tflite d7fde8ac11f8ce03f8663775bfc323f4fc9f2a38062b4f4efa142874ef5b2a48 2071408 file:hand_landmark_lite.tflite
"

me="fetch_models.sh"
die() { echo "$me: error: $*" >&2; exit 1; }

check_only=0
dir=""
for a in "$@"; do
  case "$a" in
    --check) check_only=1 ;;
    -h|--help) sed -n '2,11p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    -*) die "unknown option '$a' (usage: tools/fetch_models.sh [--check] [DIR])" ;;
    *) [[ -z "$dir" ]] || die "more than one DIR given ('$dir', '$a')"; dir="$a" ;;
  esac
done
if [[ -z "$dir" ]]; then
  if [[ -n "${HAPTIC_MODELS:-}" ]]; then dir="$HAPTIC_MODELS"
  else
    [[ -n "${XDG_CACHE_HOME:-}" || -n "${HOME:-}" ]] || die "neither HOME nor XDG_CACHE_HOME is set: give DIR"
    dir="${XDG_CACHE_HOME:-$HOME/.cache}/haptic-vk/models"
  fi
fi

command -v sha256sum >/dev/null || die "sha256sum not found (Debian package coreutils)"
sha_of() { sha256sum "$1" | cut -d' ' -f1; }
# 0 when $1 exists with the SHA-256 $2.
is_good() { [[ -f "$1" ]] && [[ "$(sha_of "$1")" == "$2" ]]; }

missing=()
while read -r name sha bytes src; do
  [[ -n "$name" ]] || continue
  if is_good "$dir/$name" "$sha"; then continue; fi
  if [[ -e "$dir/$name" ]]; then
    echo "$me: $dir/$name has the wrong content ($(stat -c %s "$dir/$name") bytes, expected $bytes with SHA-256 $sha)" >&2
  fi
  missing+=("$name")
done <<< "$MODELS"

if ((${#missing[@]} == 0)); then
  echo "$me: the four models are present and verified in $dir"
  exit 0
fi
if ((check_only)); then
  die "missing or wrong in $dir: ${missing[*]} (run tools/fetch_models.sh${dir:+ $dir} to fetch them)"
fi

command -v npm >/dev/null || die "npm not found: install it (Debian: apt-get install npm nodejs, or tools/setup.sh)"
command -v tar >/dev/null || die "tar not found"
mkdir -p "$dir" || die "cannot create the folder $dir"
[[ -w "$dir" ]] || die "the folder $dir is not writable"

work=$(mktemp -d "${TMPDIR:-/tmp}/haptic-fetch-models.XXXXXX")
partials=()
cleanup() { rm -rf "$work"; for p in "${partials[@]}"; do rm -f "$p"; done; }
trap cleanup EXIT
trap 'exit 130' INT TERM

echo "$me: npm pack $PKG_SPEC ..."
if ! (cd "$work" && npm pack --silent "$PKG_SPEC" >"$work/npm.log" 2>&1); then
  cat "$work/npm.log" >&2
  die "npm pack $PKG_SPEC failed (network or registry; npm's output is above)"
fi
tgz="$work/$PKG_TGZ"
[[ -f "$tgz" ]] || die "npm pack did not produce $PKG_TGZ (got: $(ls "$work" | tr '\n' ' '))"
got=$(sha_of "$tgz")
[[ "$got" == "$PKG_SHA256" ]] ||
  die "$PKG_TGZ has SHA-256 $got, expected $PKG_SHA256 (the registry served different bytes; not used)"

mkdir "$work/x"
tar -xzf "$tgz" -C "$work/x" "package/$PACKED" package/hand_landmark_full.tflite \
    package/hand_landmark_lite.tflite || die "$PKG_TGZ: cannot extract the model files"
pkg="$work/x/package"
packed_size=$(stat -c %s "$pkg/$PACKED")
[[ "$packed_size" == "$PACKED_BYTES" ]] || die "$PACKED is $packed_size bytes, expected $PACKED_BYTES"

while read -r name sha bytes src; do
  [[ -n "$name" ]] || continue
  [[ " ${missing[*]} " == *" $name "* ]] || continue
  tmp="$dir/.$name.partial.$$"
  partials+=("$tmp")
  case "$src" in
    file:*) cp "$pkg/${src#file:}" "$tmp" ;;
    packed:*)
      IFS=: read -r _ begin end <<< "$src"
      dd if="$pkg/$PACKED" of="$tmp" iflag=skip_bytes,count_bytes skip="$begin" \
         count="$((end - begin))" bs=1M status=none ;;
  esac
  chmod 0644 "$tmp"   # not the package's modes (some are executable or read-only)
  size=$(stat -c %s "$tmp")
  [[ "$size" == "$bytes" ]] || die "$name: extracted $size bytes, expected $bytes"
  got=$(sha_of "$tmp")
  [[ "$got" == "$sha" ]] || die "$name: extracted file has SHA-256 $got, expected $sha"
  mv -f "$tmp" "$dir/$name"
  echo "$me: $dir/$name ($bytes bytes, SHA-256 verified)"
done <<< "$MODELS"
echo "$me: the four models are present and verified in $dir"
