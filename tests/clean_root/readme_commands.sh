#!/usr/bin/env bash
# README's two opening commands exactly as README writes them (the command lines of its first
# ```sh block), run from the top of the source tree; .ci/run runs this inside a clean Debian
# root, so a package that tools/packages.txt forgets fails here as it would for a new user.
set -euo pipefail
cd "$(dirname "$0")/../.."
mapfile -t cmds < <(awk '/^```sh$/ {f = 1; next} f && /^```$/ {exit} f' README.md |
                    grep -v '^[[:space:]]*#' | sed '/^[[:space:]]*$/d')
if ((${#cmds[@]} != 2)); then
  echo "readme_commands.sh: README's first sh block has ${#cmds[@]} command lines, expected 2" >&2
  exit 1
fi
for c in "${cmds[@]}"; do
  echo "== README: $c"
  t0=$(date +%s)
  bash -euo pipefail -c "$c"
  echo "== README command done in $(( $(date +%s) - t0 )) s: $c"
done
