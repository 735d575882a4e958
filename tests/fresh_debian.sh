#!/usr/bin/env bash
# The README's first command on a fresh Debian 12, timed: a minimal root
# (debootstrap --variant=minbase bookworm) with this repository's committed
# tree copied in, the command run in a chroot exactly as README.md writes it.
# Prints its exit status, wall time and the number of compiler warnings.
# Needs root, debootstrap and the Debian mirror; not part of ctest or CI.
# usage: tests/fresh_debian.sh WORKDIR [second]   (second: the README's second command instead)
set -euo pipefail
work=${1:?usage: tests/fresh_debian.sh WORKDIR [second]}
line=3
[ "${2:-}" = second ] && line=4
repo=$(cd "$(dirname "$0")/.." && pwd)
pristine="$work/pristine" root="$work/root"
mkdir -p "$work"
if [ ! -d "$pristine" ]; then
  command -v debootstrap >/dev/null || apt-get install -y -qq debootstrap
  debootstrap --variant=minbase bookworm "$pristine" http://deb.debian.org/debian
fi
rm -rf "$root" && cp -a "$pristine" "$root"
mkdir -p "$root/root/imrobust"
git -C "$repo" archive HEAD | tar -x -C "$root/root/imrobust"
cp /etc/resolv.conf "$root/etc/resolv.conf"
mount -t proc proc "$root/proc"
mount --rbind /dev "$root/dev"
mount --rbind /sys "$root/sys"
trap 'umount -l "$root/proc" "$root/dev" "$root/sys"' EXIT
cmd=$(sed -n "${line}p" "$repo/README.md" | sed 's/^    //')
echo "fresh_debian: $cmd"
start=$(date +%s)
rc=0
chroot "$root" /bin/bash -c "cd /root/imrobust && $cmd" > "$work/log" 2>&1 || rc=$?
end=$(date +%s)
echo "fresh_debian: exit $rc, $((end - start)) s wall, $(grep -c 'warning:' "$work/log" || true) compiler warnings (log: $work/log)"
