#!/usr/bin/env bash
# The whole stack on loopback, one command:
#   clearcert-calibration (SQLite, plaintext on 127.0.0.1)  ◀─gRPC─  clearcert-evaluator  ◀─DDS─  clearcert-replay-planner
# The planner replays the calibration sessions of the recorded traffic; the operator (this
# script, with `clearcert calib`) freezes one version per pipeline (the planner's identity ×
# each statistic, read off the residuals) from their residuals and
# points `production` at it; the planner replays the test sessions, which the evaluator now
# certifies; Table I is printed from the residuals that came back — the same numbers as
# `clearcert replay` on the same data and seed (tests/evaluator checks that).
#
# Environment: CLEARCERT_BUILD_DIR (default build/release), CLEARCERT_DATA (default
# ../shared/data/interaction when present, else the SUMO world generated into
# $CLEARCERT_BUILD_DIR/world, see data-source.sh), CLEARCERT_SEED (1), CLEARCERT_DEMO_OUT (default
# $CLEARCERT_BUILD_DIR/demo), CLEARCERT_DDS_DOMAIN (default: derived from the pid),
# CLEARCERT_DEMO_NO_BUILD (set: do not build, the binaries must exist). A relative path in
# CLEARCERT_BUILD_DIR, CLEARCERT_DATA or CLEARCERT_DEMO_OUT is relative to the directory the
# script is run from; the defaults are in the checkout.
set -euo pipefail
# Made absolute before the script moves to the checkout, where a relative CLEARCERT_DATA was
# looked up ("interaction: not a directory") and a relative CLEARCERT_DEMO_OUT written.
for var in CLEARCERT_BUILD_DIR CLEARCERT_DATA CLEARCERT_DEMO_OUT; do
  if [[ -n ${!var:-} ]]; then
    printf -v "$var" %s "$(realpath -m -- "${!var}")"
    export "$var"
  fi
done
cd "$(dirname "$0")/../.."
root=$PWD
build=${CLEARCERT_BUILD_DIR:-build/release}
seed=${CLEARCERT_SEED:-1}
out=${CLEARCERT_DEMO_OUT:-$build/demo}
domain=${CLEARCERT_DDS_DOMAIN:-$((100 + $$ % 100))}

bins=("$build/services/calibration/clearcert-calibration" "$build/services/evaluator/clearcert-evaluator"
      "$build/examples/replay_planner/clearcert-replay-planner" "$build/cli/clearcert")
# Build (a no-op when up to date) unless told not to (the test that runs this script is
# already inside a build).
if [[ -z ${CLEARCERT_DEMO_NO_BUILD:-} ]]; then
  if [[ ! -f $build/CMakeCache.txt ]]; then
    echo "demo: configuring $build"
    if [[ $build == build/release || $build == "$root/build/release" ]]; then
      deploy/install-deps.sh
      cmake --preset release >/dev/null
    else
      cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Release >/dev/null
    fi
  fi
  cmake --build "$build" --target clearcert clearcert-calibration clearcert-evaluator \
    clearcert-replay-planner | grep -v '^ninja: no work to do' || true
fi
for b in "${bins[@]}"; do [[ -x $b ]] || { echo "demo: $b is missing"; exit 1; }; done
calibration_bin=${bins[0]} evaluator_bin=${bins[1]} planner_bin=${bins[2]} clearcert_bin=${bins[3]}

source deploy/local/data-source.sh
if [[ -n $data_builtin ]]; then
  # The built-in world: made once, reused while its inputs (sites, seed, SUMO) are unchanged.
  "$clearcert_bin" simulate --out "$data" --seed 1 --quiet | sed -n '1s/^/demo: /p'
fi
if [[ $data_kind == sumo ]]; then
  world=$(tr -d '\n' <"$data_world")
  version=$(sed -n 's/.*"sumo_version": *"\([^"]*\)".*/\1/p' <<<"$world")
  world_seed=$(sed -n 's/.*"seed": *\([0-9]*\).*/\1/p' <<<"$world")
  echo "demo: data: simulated traffic (SUMO $version, seed $world_seed) in $data"
else
  echo "demo: data: recorded traffic in $data"
fi

work=$(mktemp -d /tmp/clearcert-demo.XXXXXX)
pids=()
cleanup() {
  for pid in "${pids[@]}"; do kill "$pid" 2>/dev/null || true; done
  for pid in "${pids[@]}"; do wait "$pid" 2>/dev/null || true; done
  rm -rf "$work"
}
trap cleanup EXIT
mkdir -p "$out"
# This run's outputs only: versions.txt is appended to below, and kept the versions of stores
# that earlier runs' temporary databases held.
rm -f "$out"/calibration-residuals.csv "$out"/test-residuals.csv "$out"/table1.md \
  "$out"/versions.txt

# Tokens for this run only; the service stores their SHA-256.
vehicle_token=$(openssl rand -hex 16)
operator_token=$(openssl rand -hex 16)
sha() { printf %s "$1" | sha256sum | cut -d' ' -f1; }
cat >"$work/calibration.yaml" <<YAML
listen: 127.0.0.1:0
database: $work/calibration.sqlite
insecure: true
log: {level: warn}
tokens:
  - {name: demo-vehicle, role: vehicle, sha256: $(sha "$vehicle_token")}
  - {name: demo-operator, role: operator, sha256: $(sha "$operator_token")}
YAML
"$calibration_bin" --config "$work/calibration.yaml" --port-file "$work/port" >"$out/calibration.log" 2>&1 &
pids+=($!)
for _ in $(seq 200); do [[ -s $work/port ]] && break; sleep 0.05; done
[[ -s $work/port ]] || { echo "demo: the calibration service did not start"; cat "$out/calibration.log"; exit 1; }
port=$(cat "$work/port")
echo "demo: calibration service on 127.0.0.1:$port (SQLite $work/calibration.sqlite)"

# linger_seconds 0: each residual ships at once, since the replay's phases end by waiting for
# every residual's acknowledgement (a vehicle lingers, docs/evaluator.md).
cat >"$work/evaluator.yaml" <<YAML
log_level: warn
dds: {domain_id: $domain, qos_file: $root/deploy/qos/clearcert.xml}
calibration: {address: "127.0.0.1:$port", insecure: true, token: "$vehicle_token", alias: production, eta: 0.10}
spool: {path: $work/evaluator-spool.sqlite, linger_seconds: 0}
YAML
"$evaluator_bin" --config "$work/evaluator.yaml" >"$out/evaluator.log" 2>&1 &
pids+=($!)
for _ in $(seq 200); do grep -q '^ready' "$out/evaluator.log" 2>/dev/null && break; sleep 0.05; done
grep -q '^ready' "$out/evaluator.log" || { echo "demo: the evaluator did not start"; cat "$out/evaluator.log"; exit 1; }
echo "demo: evaluator on DDS domain $domain"

"$planner_bin" --data "$data" --seed "$seed" --domain-id "$domain" \
  --qos-file "$root/deploy/qos/clearcert.xml" --out "$out" --continue-file "$work/continue" \
  >"$out/planner.out" 2> >(tee "$out/planner.log" >&2) &
planner=$!
pids+=($planner)
while [[ ! -s $out/calibration-residuals.csv ]]; do
  kill -0 "$planner" 2>/dev/null || { echo "demo: the planner stopped"; exit 1; }
  sleep 0.2
done

calib() { "$clearcert_bin" calib --address "127.0.0.1:$port" --insecure --token "$operator_token" "$@"; }
# One version per pipeline that produced residuals: the planner's identity combined with each
# statistic, as the evaluator wrote it into every residual (columns statistic, fingerprint).
while read -r statistic fingerprint; do
  version=$(calib freeze --fingerprint "$fingerprint" --statistic "$statistic" --eta 0.1 --eta 0.05 \
              --sessions-from "$out/calibration-residuals.csv" --split calibration \
              --note "demo seed $seed" | tee -a "$out/versions.txt" | awk '/^version/ {print $2; exit}')
  calib alias --fingerprint "$fingerprint" production "$version" >/dev/null
  echo "demo: froze $statistic ($fingerprint) as version $version, production -> $version"
done < <(awk -F, 'NR > 1 {print $4, $5}' "$out/calibration-residuals.csv" | sort -u)
touch "$work/continue"

status=0
wait "$planner" || status=$?
echo
cat "$out/planner.out" | grep -v '^calibration-done'
echo
echo "demo: outputs in $out (table1.md, calibration-residuals.csv, test-residuals.csv, versions.txt, logs)"
exit $status
