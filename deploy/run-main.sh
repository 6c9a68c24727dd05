#!/usr/bin/env bash
# The README's main job: install dependencies, build, and run the batched-margin benchmark.
set -euo pipefail
cd "$(dirname "$0")/.."
deploy/install-deps.sh
cmake --preset release
cmake --build --preset release
build/release/bench/common/bench_margins "$@"
