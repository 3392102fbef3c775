#!/usr/bin/env bash
# Install what scripts/uml-vcan.sh needs, from Debian's packages. Idempotent:
# does nothing (not even `apt-get update`) when all is installed already.
# Run as root.
#
#   scripts/uml-vcan-deps.sh [--check]
#
#   --check   afterwards boot the UML once and check that vcan0 is up
#
# Packages:
#   user-mode-linux   the UML kernel (/usr/bin/linux.uml) and its modules
#                     (/usr/lib/uml/modules/<version>/: can, can-raw, can-dev,
#                     vcan, ipv6, ...)
#   busybox-static    insmod and poweroff for the init script inside
#   iproute2          `ip link add ... type vcan`
#   gcc, libc6-dev    to build uml-vcan.sh's small ptrace shim (see there)
#   xz-utils, zstd    to unpack compressed modules, if a kernel ships them so
#   util-linux        setsid, mount, mountpoint
set -euo pipefail

pkgs=(user-mode-linux busybox-static iproute2 gcc libc6-dev xz-utils zstd util-linux)

missing=()
for p in "${pkgs[@]}"; do
    st=$(dpkg-query -W -f='${db:Status-Abbrev}' "$p" 2>/dev/null || true)
    case "$st" in ii*) ;; *) missing+=("$p") ;; esac
done

if [ ${#missing[@]} -gt 0 ]; then
    if [ "$(id -u)" != 0 ]; then
        echo "uml-vcan-deps: need root to install: ${missing[*]}" >&2
        exit 1
    fi
    echo "uml-vcan-deps: installing ${missing[*]}" >&2
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -q >/dev/null
    apt-get install -y -q --no-install-recommends "${missing[@]}" >/dev/null
fi

kver=$(/usr/bin/linux.uml --version 2>/dev/null | head -n1 | tr -d '[:space:]')
if [ -z "$kver" ] || [ ! -f "/usr/lib/uml/modules/$kver/modules.dep" ]; then
    echo "uml-vcan-deps: user-mode-linux is installed but its modules for '$kver' are missing" >&2
    exit 1
fi

if [ "${1:-}" = --check ]; then
    here=$(cd "$(dirname "$0")" && pwd)
    "$here/uml-vcan.sh" --timeout 60 -- sh -c 'ip -br link show vcan0 | grep -q UP' \
        || { echo "uml-vcan-deps: the UML check failed" >&2; exit 1; }
    echo "uml-vcan-deps: ok (UML $kver, vcan0 up)" >&2
fi
