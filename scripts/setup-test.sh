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
