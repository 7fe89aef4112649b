#!/usr/bin/env bash
# Headless browser for the frontend tests (tests/frontend): Debian's chromium at /usr/bin/chromium.
# Playwright drives it by executable path (no `playwright install`, no download).
# Installs the Debian package only where missing; idempotent and quiet when it is there.
set -euo pipefail

[ -x /usr/bin/chromium ] && exit 0

if [ "$(id -u)" -ne 0 ]; then
    if command -v sudo >/dev/null 2>&1; then
        SUDO=(sudo -n)
    else
        echo "system-deps-browser: need root to install chromium" >&2
        exit 1
    fi
else
    SUDO=()
fi
echo "system-deps-browser: installing chromium" >&2
export DEBIAN_FRONTEND=noninteractive
"${SUDO[@]}" apt-get update -qq >/dev/null
"${SUDO[@]}" apt-get install -y -qq --no-install-recommends chromium fonts-dejavu-core >/dev/null
