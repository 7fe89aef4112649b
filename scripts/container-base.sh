#!/usr/bin/env bash
# A base image for the Dockerfile without a registry: Debian bookworm's root file system made by
# debootstrap (Python 3.11 with its venv module), carrying this machine's CA bundle (so that pip
# in the build reaches the package index through a TLS-inspecting proxy), imported into podman.
#
#   bash scripts/container-base.sh [NAME]          (default localhost/spinweb-base:bookworm)
#   podman build --pull=never --build-arg BASE_IMAGE=localhost/spinweb-base:bookworm \
#       --isolation chroot --network host -t spinweb .
#
# Needs root, debootstrap and podman (scripts/system-deps-container.sh). About 40 s; an image of
# that name made from the same recipe and CA bundle is kept and reused (it prints its name).
set -euo pipefail

name=${1:-localhost/spinweb-base:bookworm}
suite=bookworm
packages=python3,python3-venv,python-is-python3,ca-certificates
ca=/etc/ssl/certs/ca-certificates.crt
[ -f "$ca" ] || { echo "container-base: no CA bundle at $ca" >&2; exit 1; }
stamp=$( (echo "$suite $packages"; cat "$ca") | sha256sum | cut -c1-16)

if podman image exists "$name" \
    && [ "$(podman image inspect --format '{{index .Labels "spinweb.base"}}' "$name")" = "$stamp" ]
then
    echo "$name"
    exit 0
fi

work=$(mktemp -d /var/tmp/spinweb-base.XXXXXX)
trap 'rm -rf "$work"' EXIT
echo "container-base: debootstrap $suite into $work (about 40 s)" >&2
if ! debootstrap --variant=minbase --include="$packages" "$suite" "$work/root" \
    >"$work/debootstrap.log" 2>&1; then
    tail -n 30 "$work/debootstrap.log" >&2
    exit 1
fi
cp "$ca" "$work/root/etc/ssl/certs/ca-certificates.crt"
# the downloaded packages and the package lists: 100 MB that no image needs
rm -rf "$work"/root/var/cache/apt/archives/*.deb "$work"/root/var/lib/apt/lists/*
tar -C "$work/root" -c . | podman import --quiet \
    --change "LABEL spinweb.base=$stamp" \
    --change "ENV LANG=C.UTF-8" \
    --change "ENV PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin" \
    --change 'CMD ["python3"]' \
    - "$name" >/dev/null
echo "$name"
