#!/usr/bin/env bash
# Installs everything the test suite needs on a fresh machine: system packages (as root, via
# apt-get) and the package with its test extra.
#   firmware/install-deps.sh       AVR toolchain and simavr (the arm controller's tests)
#   chromium, chromium-driver      headless browser that renders the reproduction report
set -euo pipefail
cd "$(dirname "$0")/.."
firmware/install-deps.sh
scripts/install-debian-packages.sh chromium chromium-driver
python -m pip install -q -e ".[test]"
# RotorPy, the independent reference of tests/test_vehicles.py (open-loop agreement of the
# vehicle models). Not in the test extra: RotorPy 1.1.1 pins gymnasium 0.29, the project's
# envs need gymnasium >= 1.0; installed without its dependencies, since rotorpy.vehicles
# (all the tests import) needs only numpy and scipy.
python -m pip install -q --no-deps "rotorpy==1.1.1"
