#!/usr/bin/env bash
# Installs the Debian packages that build the arm firmware and run it in the emulator:
#   gcc-avr, binutils-avr, avr-libc   AVR cross compiler, binutils (avr-size), C library
#   arduino-core-avr, arduino-mk      the Arduino core and its command-line Makefile
#                                     (arduino-mk pulls in the arduino IDE package and a JRE)
#   simavr, libsimavr-dev             the AVR simulator and its library (the pty bridge)
#   make, gcc, libc6-dev              building, and building the bridge
# Flashing a real Nano also needs avrdude (docs/hardware.md); it is not needed here.
set -euo pipefail
exec "$(dirname "$0")/../scripts/install-debian-packages.sh" gcc-avr binutils-avr avr-libc \
    arduino-core-avr arduino-mk simavr libsimavr-dev make gcc libc6-dev
