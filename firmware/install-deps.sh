#!/usr/bin/env bash
# Installs the Debian packages that build the arm firmware and run it in the emulator:
#   gcc-avr, binutils-avr, avr-libc   AVR cross compiler, binutils (avr-size), C library
#   arduino-core-avr, arduino-mk      the Arduino core and its command-line Makefile
#                                     (arduino-mk pulls in the arduino IDE package and a JRE)
#   simavr, libsimavr-dev             the AVR simulator and its library (the pty bridge)
#   make, gcc, libc6-dev              building, and building the bridge
# Idempotent: installs only what is missing, and touches apt's lists only then.
# Flashing a real Nano also needs avrdude (docs/hardware.md); it is not needed here.
set -euo pipefail

PACKAGES=(gcc-avr binutils-avr avr-libc arduino-core-avr arduino-mk simavr libsimavr-dev
          make gcc libc6-dev)

missing=()
for p in "${PACKAGES[@]}"; do
    if [[ "$(dpkg-query -W -f='${Status}' "$p" 2>/dev/null)" != "install ok installed" ]]; then
        missing+=("$p")
    fi
done
if ((${#missing[@]} == 0)); then
    echo "install-deps: all ${#PACKAGES[@]} packages present"
    exit 0
fi

SUDO=()
if ((EUID != 0)); then
    command -v sudo >/dev/null || { echo "install-deps: run as root (or install sudo)" >&2; exit 1; }
    SUDO=(sudo)
fi
echo "install-deps: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
"${SUDO[@]}" apt-get update -qq
"${SUDO[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}"
echo "install-deps: done"
