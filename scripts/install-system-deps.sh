#!/usr/bin/env bash
# Installs the Debian packages listed in scripts/system-packages.txt when any is missing.
# As root it runs apt-get; otherwise it prints the exact command and fails, so nothing
# half-installed is mistaken for a working setup.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
mapfile -t pkgs < <(grep -vE '^\s*(#|$)' "$here/system-packages.txt")
missing=()
for p in "${pkgs[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q 'install ok installed' || missing+=("$p")
done
[ ${#missing[@]} -eq 0 ] && exit 0
cmd="apt-get update && DEBIAN_FRONTEND=noninteractive apt-get install -y ${missing[*]}"
if [ "$(id -u)" -ne 0 ]; then
  echo "install-system-deps: missing Debian packages: ${missing[*]}" >&2
  echo "install-system-deps: run as root:  sudo sh -c '$cmd'" >&2
  exit 1
fi
echo "install-system-deps: installing ${missing[*]}"
# A ":arch" suffix (liberfa-dev:arm64 for the static Pi build) needs that architecture enabled.
for p in "${missing[@]}"; do
  case "$p" in *:*) a=${p#*:}; dpkg --print-foreign-architectures | grep -qx "$a" || dpkg --add-architecture "$a";; esac
done
apt-get update -q
DEBIAN_FRONTEND=noninteractive apt-get install -y -q "${missing[@]}"
