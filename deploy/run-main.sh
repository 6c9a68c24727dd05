#!/usr/bin/env bash
# The README's main job: install dependencies, build, and run the full-stack demo on the
# bundled recordings (calibration service + evaluator + replay planner on loopback), which
# prints the paper's Table I. Arguments are passed as environment overrides, see demo.sh.
set -euo pipefail
cd "$(dirname "$0")/.."
deploy/install-deps.sh
cmake --preset release
cmake --build --preset release
CLEARCERT_DEMO_NO_BUILD=1 exec deploy/local/demo.sh
