#!/usr/bin/env bash
# A clean Debian 12 root, to try the project as a new user on a fresh machine would: nothing in it
# but what `mmdebstrap --variant=apt` makes, plus the host's registry settings (what its apt and
# npm clients are configured with, so the root reaches the same archive and registry). CI runs
# README's commands in one and installs the .deb in another (.ci/run).
#
#   tools/clean_root.sh make TAR              the base root, as a tarball (about a minute)
#   tools/clean_root.sh unpack TAR DIR        a new root in DIR (which must not exist)
#   tools/clean_root.sh exec DIR [--bind HOST:ROOT]... -- CMD...
#                                             CMD inside DIR as root, in a mount namespace of its
#                                             own (proc, sys, dev and the binds vanish with it)
#
# Downloads are shared between roots and runs through HAPTIC_CLEAN_ROOT_APT_CACHE (default
# /var/cache/haptic-vk/clean-root-apt), mounted as the root's /var/cache/apt/archives. Needs root
# and mmdebstrap (Debian package mmdebstrap).
set -euo pipefail
me="clean_root.sh"
die() { echo "$me: error: $*" >&2; exit 1; }
[[ $(id -u) -eq 0 ]] || die "must run as root (chroot, mounts)"
apt_cache="${HAPTIC_CLEAN_ROOT_APT_CACHE:-/var/cache/haptic-vk/clean-root-apt}"

# The host's settings for its package clients, copied into the root at the same paths. apt: the
# sources and every apt.conf.d file that sets how the archive is reached (Acquire::...), but not
# the host's other apt habits (docker-clean would empty the shared download cache). npm: its
# config files. Both: the host's local CA certificates (an egress proxy's, say), which
# update-ca-certificates adds to the root's bundle that apt, npm and node are pointed at.
host_settings() {
  local f
  for f in /etc/apt/sources.list /etc/apt/sources.list.d/*.list /etc/apt/sources.list.d/*.sources; do
    [[ -f "$f" ]] && echo "$f"
  done
  for f in /etc/apt/apt.conf.d/* /etc/apt/auth.conf.d/*; do
    [[ -f "$f" ]] && grep -q -E '^[[:space:]]*Acquire|^[[:space:]]*machine' "$f" && echo "$f"
  done
  for f in /etc/npmrc /usr/etc/npmrc "$HOME/.npmrc" /usr/local/share/ca-certificates/*.crt; do
    [[ -f "$f" ]] && echo "$f"
  done
  return 0
}

# The environment inside: a fresh login's, plus the host's variables that configure the package
# clients (CA bundles, proxies, npm settings) and CI (so tests fail instead of skipping).
root_env() {
  local v
  printf '%s\n' "HOME=/root" "PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin" \
         "LANG=C.UTF-8" "TERM=${TERM:-dumb}"
  while IFS='=' read -r v _; do
    case "$v" in
      CI|NODE_EXTRA_CA_CERTS|SSL_CERT_FILE|SSL_CERT_DIR|CURL_CA_BUNDLE|REQUESTS_CA_BUNDLE|\
      [Hh][Tt][Tt][Pp]_[Pp][Rr][Oo][Xx][Yy]|[Hh][Tt][Tt][Pp][Ss]_[Pp][Rr][Oo][Xx][Yy]|\
      [Nn][Oo]_[Pp][Rr][Oo][Xx][Yy]|npm_config_*|NPM_CONFIG_*) echo "$v=${!v}" ;;
    esac
  done < <(env)
}

make_base() {
  local tar="$1"
  command -v mmdebstrap >/dev/null || die "mmdebstrap not found (apt-get install mmdebstrap)"
  local sources=() f hooks=()
  local to
  for f in $(host_settings); do
    case "$f" in
      /etc/apt/sources.list*) sources+=("$f"); continue ;;  # mmdebstrap writes these itself
      "$HOME/.npmrc") to=/root/.npmrc ;;
      *) to="$f" ;;
    esac
    hooks+=(--customize-hook="mkdir -p \"\$1$(dirname "$to")\" && cp -p '$f' \"\$1$to\"")
  done
  ((${#sources[@]})) || die "the host has no apt sources (/etc/apt/sources.list*)"
  # The host's own sources file(s) go in as the root's (one MIRROR argument each).
  mmdebstrap --quiet --variant=apt --include=ca-certificates \
    "${hooks[@]}" --customize-hook='chroot "$1" update-ca-certificates >/dev/null' \
    bookworm "$tar" "${sources[@]}"
}

unpack() {
  local tar="$1" dir="$2"
  [[ -f "$tar" ]] || die "$tar: no such base root (tools/clean_root.sh make $tar)"
  [[ ! -e "$dir" ]] || die "$dir exists: a clean root goes into a new folder"
  mkdir -p "$dir"
  tar -xf "$tar" -C "$dir" --numeric-owner
}

exec_in() {
  local dir="$1"; shift
  [[ -x "$dir/usr/bin/apt-get" ]] || die "$dir is not an unpacked root"
  local binds=()
  while (($#)) && [[ "$1" != "--" ]]; do
    [[ "$1" == --bind ]] || die "exec: expected --bind HOST:ROOT or --, got '$1'"
    binds+=("$2"); shift 2
  done
  [[ "${1:-}" == "--" ]] || die "exec: no command (exec DIR [--bind HOST:ROOT]... -- CMD...)"
  shift
  mkdir -p "$apt_cache/partial"
  binds+=("$apt_cache:/var/cache/apt/archives")
  local env_args
  mapfile -t env_args < <(root_env)
  # One private mount namespace: everything mounted here is gone when the command ends, however
  # it ends, so nothing of the host stays mounted under DIR.
  unshare --mount --propagation private --fork -- bash -euo pipefail -c '
    root="$1"; shift
    mount -t proc proc "$root/proc"
    mount --rbind /sys "$root/sys"
    mount --rbind /dev "$root/dev"
    while [[ "$1" != "--binds-end" ]]; do
      host="${1%%:*}" inside="${1#*:}"; shift
      mkdir -p "$root$inside"
      mount --bind "$host" "$root$inside"
    done
    shift
    exec chroot "$root" /usr/bin/env -i "$@"
  ' bash "$dir" "${binds[@]}" --binds-end "${env_args[@]}" "$@"
}

case "${1:-}" in
  make) (($# == 2)) || die "usage: $me make TAR"; make_base "$2" ;;
  unpack) (($# == 3)) || die "usage: $me unpack TAR DIR"; unpack "$2" "$3" ;;
  exec) (($# >= 3)) || die "usage: $me exec DIR [--bind HOST:ROOT]... -- CMD..."; shift; exec_in "$@" ;;
  -h|--help) sed -n '2,15p' "$0" | sed 's/^# \{0,1\}//' ;;
  *) die "usage: $me make TAR | unpack TAR DIR | exec DIR [--bind HOST:ROOT]... -- CMD..." ;;
esac
