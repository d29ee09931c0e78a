#!/usr/bin/env bash
# The .deb on its own, as a user installs it on a fresh Debian 12 with nothing of the source
# tree: apt pulls its dependencies, the models come through the program (`haptic models fetch`),
# and the demo, the hand tracker on a real clip and the Python module work.
#
#   package_check.sh DEB CLIP      (as root, inside a clean root: .ci/run does that)
set -uo pipefail
deb="$1" clip="$2"
passed=0 failed=0
ok() { echo "ok: $1"; passed=$((passed + 1)); }
bad() { echo "FAIL: $1"; failed=$((failed + 1)); }
check() { local what="$1"; shift; if "$@"; then ok "$what"; else bad "$what"; fi; }
work=$(mktemp -d)
cd "$work"

export DEBIAN_FRONTEND=noninteractive
apt-get update -qq
# Recommends included, as `apt-get install ./file.deb` does by default: npm comes with them.
if apt-get install -y -qq "$deb" >"$work/apt.log" 2>&1; then ok "apt-get install $deb"
else cat "$work/apt.log"; bad "apt-get install $deb"; echo "0 passed, 1 failed"; exit 1; fi
check "haptic is on PATH at /usr/bin/haptic" test "$(command -v haptic)" = /usr/bin/haptic

# Before the models are there, every path to them names the command that fetches them.
haptic models check >"$work/check0.out" 2>&1; rc=$?
check "haptic models check fails without the models" test "$rc" -eq 1
check "... and names haptic models fetch" grep -q "run haptic models fetch" "$work/check0.out"
haptic detect --video "$clip" --out "$work/det0" >"$work/det0.out" 2>&1; rc=$?
check "haptic detect fails without the models" test "$rc" -ne 0
check "... naming the missing model and haptic models fetch" \
  grep -q "detector model missing.*haptic models fetch" "$work/det0.out"

check "haptic models fetch" haptic models fetch
check "haptic models check passes after it" haptic models check
haptic models fetch >"$work/fetch2.out" 2>&1
check "a second fetch downloads nothing" grep -q "(0 fetched now)" "$work/fetch2.out"
check "haptic models path is the user's cache" test "$(haptic models path)" = /root/.cache/haptic-vk/models

check "haptic demo" haptic demo --out "$work/demo"
check "... wrote summary.json" test -s "$work/demo/summary.json"
check "haptic detect on a real clip" haptic detect --video "$clip" --out "$work/det"
check "... found a hand track" python3 -c "
import json, sys
d = json.load(open('$work/det/boxes.json'))
sys.exit(0 if any(sum(b is not None for b in t['boxes']) > 0 for t in d['tracks']) else 1)"
check "python3 -c 'import haptic_vk' (from outside any source tree)" \
  /usr/bin/python3 -c "import haptic_vk; assert haptic_vk.devices() is not None"

echo "package_check: $passed passed, $failed failed"
((failed == 0))
