#!/usr/bin/env bash
# Servers the job-queue tests (tests/jobs) run on loopback: redis-server and PostgreSQL.
# Installs the Debian packages only where missing; idempotent and quiet when all is there.
set -euo pipefail

need=()
command -v redis-server >/dev/null 2>&1 || [ -x /usr/bin/redis-server ] || need+=(redis-server)
if ! ls /usr/lib/postgresql/*/bin/initdb >/dev/null 2>&1; then
    need+=(postgresql)
fi
[ ${#need[@]} -eq 0 ] && exit 0

if [ "$(id -u)" -ne 0 ]; then
    if command -v sudo >/dev/null 2>&1; then
        SUDO=(sudo -n)
    else
        echo "system-deps-services: need root to install: ${need[*]}" >&2
        exit 1
    fi
else
    SUDO=()
fi
echo "system-deps-services: installing ${need[*]}" >&2
export DEBIAN_FRONTEND=noninteractive
"${SUDO[@]}" apt-get update -qq >/dev/null
# the packages' own services are not needed (the tests start their servers in temp dirs)
"${SUDO[@]}" apt-get install -y -qq --no-install-recommends "${need[@]}" >/dev/null
