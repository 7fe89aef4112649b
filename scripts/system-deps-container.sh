#!/usr/bin/env bash
# Container tools for the image tests (tests/container): Debian's podman, buildah and
# debootstrap. The tests build the image with `podman build --isolation chroot` on a Debian
# base made by debootstrap (scripts/container-base.sh: no registry needed) and run it with
# `buildah run --isolation chroot`; neither needs a change to the engines' configuration, so
# none is made here. Installs only what is missing; idempotent and quiet when all is there.
set -euo pipefail

need=()
command -v podman >/dev/null 2>&1 || need+=(podman)
command -v buildah >/dev/null 2>&1 || need+=(buildah)
command -v debootstrap >/dev/null 2>&1 || [ -x /usr/sbin/debootstrap ] || need+=(debootstrap)
[ ${#need[@]} -eq 0 ] && exit 0

if [ "$(id -u)" -ne 0 ]; then
    if command -v sudo >/dev/null 2>&1; then
        SUDO=(sudo -n)
    else
        echo "system-deps-container: need root to install: ${need[*]}" >&2
        exit 1
    fi
else
    SUDO=()
fi
echo "system-deps-container: installing ${need[*]}" >&2
export DEBIAN_FRONTEND=noninteractive
"${SUDO[@]}" apt-get update -qq >/dev/null
# podman pulls in its runtime (crun, conmon); the recommended rootless helpers are not needed
"${SUDO[@]}" apt-get install -y -qq --no-install-recommends "${need[@]}" >/dev/null
