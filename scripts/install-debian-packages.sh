#!/usr/bin/env bash
# Installs the Debian packages named on the command line, as root (or through sudo).
# Idempotent: installs only what is missing, and touches apt's lists only then.
set -euo pipefail

PACKAGES=("$@")

missing=()
for p in "${PACKAGES[@]}"; do
    if [[ "$(dpkg-query -W -f='${Status}' "$p" 2>/dev/null)" != "install ok installed" ]]; then
        missing+=("$p")
    fi
done
if ((${#missing[@]} == 0)); then
    echo "install-debian-packages: all ${#PACKAGES[@]} packages present"
    exit 0
fi

SUDO=()
if ((EUID != 0)); then
    command -v sudo >/dev/null || { echo "install-debian-packages: run as root (or install sudo)" >&2; exit 1; }
    SUDO=(sudo)
fi
echo "install-debian-packages: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
"${SUDO[@]}" apt-get update -qq
"${SUDO[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}"
echo "install-debian-packages: done"
