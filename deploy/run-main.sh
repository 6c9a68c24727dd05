#!/usr/bin/env bash
# The README's main job: install dependencies, build, run the batched-margin benchmark and the
# replay study.
set -euo pipefail
cd "$(dirname "$0")/.."
deploy/install-deps.sh
cmake --preset release
cmake --build --preset release
build/release/bench/common/bench_margins "$@"
# The paper's study on the bundled recordings (issue 3): prints Table I, writes replay-out/.
build/release/cli/clearcert replay --data ../shared/data/interaction --out replay-out --threads 2
