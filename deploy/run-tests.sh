#!/usr/bin/env bash
# The README's test command: install dependencies, build the Release preset, run every test.
set -euo pipefail
cd "$(dirname "$0")/.."
deploy/install-deps.sh
cmake --preset release
cmake --build --preset release
ctest --preset release "$@"
