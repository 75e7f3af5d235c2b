#!/usr/bin/env bash
# Installs everything the test suite needs on a fresh machine: system packages (as root, via
# apt-get) and the package with its test extra.
set -euo pipefail
cd "$(dirname "$0")/.."
if [ -x firmware/install-deps.sh ]; then
  firmware/install-deps.sh
fi
python -m pip install -q -e ".[test]"
