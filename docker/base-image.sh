#!/usr/bin/env bash
# docker/base-image.sh: makes the image every membrane image starts FROM, membrane-base:bookworm,
# out of Debian's packages alone (no registry is needed or reachable): debootstrap a minimal
# Debian 12 into a scratch folder, give it this machine's apt sources (and its Acquire settings:
# a proxy, a snapshot mirror's dates), and docker import it. Does nothing when the image is
# there already, unless --rebuild. Needs root (debootstrap) and a Docker daemon (DOCKER_HOST).
#
#   bash docker/base-image.sh [--rebuild]
set -euo pipefail
tag=membrane-base:bookworm
case "${1:-}" in
  "") ;;
  --rebuild) ;;
  -h|--help) sed -n '2,8p' "$0"; exit 0 ;;
  *) echo "base-image: unknown option $1 (see --help)" >&2; exit 2 ;;
esac
if [[ "${1:-}" != --rebuild ]] && docker image inspect "$tag" >/dev/null 2>&1; then
  echo "base-image: $tag is there"
  exit 0
fi
command -v debootstrap >/dev/null || { echo "base-image: debootstrap is not installed (bash .ci/deps installs it)" >&2; exit 1; }

rootfs=$(mktemp -d "${TMPDIR:-/tmp}/membrane-rootfs.XXXXXX")
trap 'rm -rf "$rootfs"' EXIT
echo "base-image: debootstrap bookworm (minbase) into $rootfs"
if ! debootstrap --variant=minbase bookworm "$rootfs" > "$rootfs.log" 2>&1; then
  tail -20 "$rootfs.log" >&2
  echo "base-image: debootstrap failed (the whole log: $rootfs.log)" >&2
  exit 1
fi
rm -f "$rootfs.log"

# The host's sources: where this machine reaches Debian is where the image does.
shopt -s nullglob
sources=(/etc/apt/sources.list.d/*.sources /etc/apt/sources.list.d/*.list)
if ((${#sources[@]})); then
  rm -f "$rootfs/etc/apt/sources.list"
  cp "${sources[@]}" "$rootfs/etc/apt/sources.list.d/"
fi
[[ -s /etc/apt/sources.list ]] && cp /etc/apt/sources.list "$rootfs/etc/apt/sources.list"
# apt.conf.d files that set only Acquire:: options (proxies, date checks of a snapshot mirror);
# the others hook host-only programs.
for conf in /etc/apt/apt.conf.d/*; do
  if ! grep -vqE '^[[:space:]]*(//.*|#.*|Acquire::.*)?$' "$conf"; then cp "$conf" "$rootfs/etc/apt/apt.conf.d/"; fi
done
# Lean images: no documentation, no caches of downloaded packages.
cat > "$rootfs/etc/dpkg/dpkg.cfg.d/membrane-no-docs" <<'CFG'
path-exclude /usr/share/doc/*
path-include /usr/share/doc/*/copyright
path-exclude /usr/share/man/*
path-exclude /usr/share/info/*
path-exclude /usr/share/locale/*
CFG
rm -rf "$rootfs/var/cache/apt/archives/"*.deb "$rootfs/var/lib/apt/lists/"*

echo "base-image: docker import as $tag"
tar -C "$rootfs" -c . | docker import --change 'ENV LANG=C.UTF-8' - "$tag" >/dev/null
echo "base-image: $tag, $(docker image inspect -f '{{.Size}}' "$tag" | awk '{printf "%.0f MB", $1 / 1e6}')"
