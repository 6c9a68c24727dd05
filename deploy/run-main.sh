#!/usr/bin/env bash
# The README's main job: install dependencies, build, and run the full-stack demo
# (calibration service + evaluator + replay planner on loopback), which prints the paper's
# Table I. The traffic: CLEARCERT_DATA, else ../shared/data/interaction when present, else the
# built-in SUMO world (generated under build/release/world). The first line says which.
# Other settings are environment overrides, see deploy/local/demo.sh; a relative
# CLEARCERT_DATA or CLEARCERT_DEMO_OUT is relative to the directory the script is run from.
set -euo pipefail
# Made absolute before the cd, for data-source.sh below and for demo.sh, which would otherwise
# resolve them against the checkout.
for var in CLEARCERT_DATA CLEARCERT_DEMO_OUT; do
  if [[ -n ${!var:-} ]]; then
    printf -v "$var" %s "$(realpath -m -- "${!var}")"
    export "$var"
  fi
done
cd "$(dirname "$0")/.."
build=build/release
source deploy/local/data-source.sh
if [[ -n $data_builtin ]]; then
  echo "clearcert main job on simulated traffic: the built-in SUMO world ($data; no recordings given)"
else
  echo "clearcert main job on $( [[ $data_kind == sumo ]] && echo simulated || echo recorded ) traffic: $data"
fi
deploy/install-deps.sh
cmake --preset release
cmake --build --preset release
CLEARCERT_DEMO_NO_BUILD=1 exec deploy/local/demo.sh
