#!/usr/bin/env bash
# A fleet calibration store on this machine: one PostgreSQL server and two clearcert-calibration
# replicas serving its one database, each replica on its own port (docs/calibration-service.md,
# "Running a fleet store").
#
#   deploy/fleet/up.sh [--dir DIR] [--pg-port N] [--ports P1,P2] [--check]
#
# --dir      where PostgreSQL's data, the replicas' configs, logs and the tokens live
#            (default /tmp/clearcert-fleet; reused when it already holds a cluster)
# --pg-port  PostgreSQL's loopback port (default 55432; 0: the first free one from 25432 up,
#            below the kernel's ephemeral ports, which any connection may take at any moment)
# --ports    the replicas' gRPC ports (default 50061,50062; 0: an ephemeral port)
# --check    bring the fleet up, push residuals through both replicas, freeze and move an alias
#            through one while the other watches it, read it back through both, stop everything
#
# Without --check it stays in the foreground until Ctrl-C, then stops the replicas and
# PostgreSQL. Plaintext gRPC on 127.0.0.1: for a machine of your own; production replicas use
# TLS and the systemd unit deploy/systemd/clearcert-calibration@.service.
# Environment: CLEARCERT_BUILD_DIR (default build/release in the checkout).
# A relative --dir or CLEARCERT_BUILD_DIR is relative to the directory the script is run from.
set -euo pipefail
dir=/tmp/clearcert-fleet pg_port=55432 ports=50061,50062 check=
while (($#)); do
  case $1 in
    --dir | --pg-port | --ports)
      # A missing value was "$2: unbound variable", exit 1.
      (($# >= 2)) && [[ -n $2 ]] || { echo "fleet: $1 needs a value (see --help)" >&2; exit 2; }
      case $1 in
        --dir) dir=$2 ;;
        --pg-port) pg_port=$2 ;;
        --ports) ports=$2 ;;
      esac
      shift 2 ;;
    --check) check=1; shift ;;
    -h | --help) sed -n '2,20p' "$0"; exit 0 ;;
    *) echo "fleet: unknown option $1 (see --help)" >&2; exit 2 ;;
  esac
done
# The caller's paths are made absolute before the script moves to the checkout: `--dir fleet`
# made a cluster and its tokens inside the checkout, not in the caller's directory.
dir=$(realpath -m -- "$dir")
build=build/release
[[ -z ${CLEARCERT_BUILD_DIR:-} ]] || build=$(realpath -m -- "$CLEARCERT_BUILD_DIR")
cd "$(dirname "$0")/../.."
IFS=, read -r -a replica_ports <<<"$ports"
pg_bin=$(ls -d /usr/lib/postgresql/*/bin 2>/dev/null | sort -V | tail -1)
# Exit code 77 (what test runners read as "skipped") when PostgreSQL is not installed.
[[ -x $pg_bin/initdb ]] || { echo "fleet: PostgreSQL is missing: apt-get install postgresql-15" >&2; exit 77; }
calibration_bin=$build/services/calibration/clearcert-calibration
clearcert_bin=$build/cli/clearcert
if [[ ! -x $calibration_bin || ! -x $clearcert_bin ]]; then
  [[ -f $build/CMakeCache.txt ]] || { deploy/install-deps.sh && cmake --preset release >/dev/null; }
  cmake --build "$build" --target clearcert clearcert-calibration
fi

# PostgreSQL refuses to run as root: as root, its files belong to the `postgres` user that the
# Debian package creates, and it runs as that user.
as_pg() { if ((EUID == 0)); then runuser -u postgres -- "$@"; else "$@"; fi; }
mkdir -p "$dir"
dir=$(cd "$dir" && pwd)
pgdata=$dir/pgdata
if [[ ! -f $pgdata/PG_VERSION ]]; then
  mkdir -p "$pgdata"
  ((EUID == 0)) && chown postgres: "$dir" "$pgdata"
  as_pg "$pg_bin/initdb" -D "$pgdata" -A trust -U postgres --no-instructions >"$dir/initdb.log"
fi
((EUID == 0)) && chown postgres: "$dir"
# glibc keeps 4 MiB at the top of each PostgreSQL process's heap instead of handing freed
# memory back after every statement (docs/calibration-service.md, "Running a fleet store");
# an operator's own GLIBC_TUNABLES wins.
pg_malloc=${GLIBC_TUNABLES:-glibc.malloc.top_pad=4194304}
start_pg() {
  rm -f "$dir/postgresql.log"
  as_pg env GLIBC_TUNABLES="$pg_malloc" "$pg_bin/pg_ctl" -D "$pgdata" -l "$dir/postgresql.log" \
    -w start -o "-c listen_addresses=127.0.0.1 -c port=$pg_port -c unix_socket_directories=$dir" \
    >/dev/null
}
pg_failed() {
  echo "fleet: PostgreSQL did not start on 127.0.0.1:$pg_port; its log ($dir/postgresql.log):" >&2
  tail -n 20 "$dir/postgresql.log" >&2 || true
  exit 1
}
if [[ $pg_port == 0 ]]; then
  # A port found free may be bound by another process before PostgreSQL binds it: then the
  # next one.
  pg_port=25432
  for attempt in 1 2 3 4 5 6 7 8; do
    while (exec 3<>"/dev/tcp/127.0.0.1/$pg_port") 2>/dev/null; do pg_port=$((pg_port + 1)); done
    start_pg && break
    grep -q 'could not bind' "$dir/postgresql.log" 2>/dev/null && ((attempt < 8)) || pg_failed
    pg_port=$((pg_port + 1))
  done
else
  start_pg || pg_failed
fi
psql() { as_pg "$pg_bin/psql" -h 127.0.0.1 -p "$pg_port" -U postgres -qAtX "$@"; }
if [[ -z $(psql -d postgres -c "SELECT 1 FROM pg_database WHERE datname = 'clearcert'") ]]; then
  psql -d postgres -c "CREATE DATABASE clearcert"
fi
uri="postgresql://postgres@127.0.0.1:$pg_port/clearcert"

# Tokens for this fleet; the replicas store their SHA-256 only.
tokens=$dir/tokens.env
if [[ ! -f $tokens ]]; then
  (umask 077; printf 'CLEARCERT_VEHICLE_TOKEN=%s\nCLEARCERT_OPERATOR_TOKEN=%s\n' \
    "$(openssl rand -hex 16)" "$(openssl rand -hex 16)" >"$tokens")
fi
source "$tokens"
sha() { printf %s "$1" | sha256sum | cut -d' ' -f1; }

pids=()
stop() {
  for pid in "${pids[@]}"; do kill "$pid" 2>/dev/null || true; done
  for pid in "${pids[@]}"; do wait "$pid" 2>/dev/null || true; done
  as_pg "$pg_bin/pg_ctl" -D "$pgdata" -w stop -m fast >/dev/null || true
}
trap stop EXIT
addresses=()
for i in "${!replica_ports[@]}"; do
  port=${replica_ports[$i]}
  config=$dir/replica-$((i + 1)).yaml
  cat >"$config" <<YAML
listen: "127.0.0.1:$port"
database: "$uri"
insecure: true
tokens:
  - {name: fleet-vehicles, role: vehicle, sha256: $(sha "$CLEARCERT_VEHICLE_TOKEN")}
  - {name: fleet-operators, role: operator, sha256: $(sha "$CLEARCERT_OPERATOR_TOKEN")}
log:
  level: info
YAML
  "$calibration_bin" --config "$config" --port-file "$dir/replica-$((i + 1)).port" \
    >"$dir/replica-$((i + 1)).log" 2>&1 &
  pids+=($!)
done
for i in "${!replica_ports[@]}"; do
  port_file=$dir/replica-$((i + 1)).port
  for _ in $(seq 100); do [[ -f $port_file ]] && break; sleep 0.1; done
  [[ -f $port_file ]] ||
    { echo "fleet: replica $((i + 1)) did not start:" >&2; cat "$dir/replica-$((i + 1)).log" >&2; exit 1; }
  addresses+=("127.0.0.1:$(<"$port_file")")
  rm -f "$port_file"
done
all=$(IFS=,; echo "${addresses[*]}")
echo "fleet: PostgreSQL on 127.0.0.1:$pg_port ($uri), replicas on ${addresses[*]}"
echo "fleet: tokens in $tokens; logs in $dir"

if [[ -n $check ]]; then
  a=${addresses[0]} b=${addresses[-1]}
  calib() { "$clearcert_bin" calib --insecure --token "$CLEARCERT_OPERATOR_TOKEN" "$@"; }
  residuals=$dir/check-residuals.csv
  {
    echo "fingerprint,statistic,vehicle,session,window,m_hat,realized_hc,d_star,plan_time,site,city"
    for s in $(seq 1 40); do
      for w in 0 1 2; do
        echo "fleetcheck,nominal,v1,s$s,$w,$(((s * 7 + w * 3) % 11)).5,$(((s * 5 + w) % 9)).25,9.0,$((s * 10 + w)),site,city"
      done
    done
  } >"$residuals"
  calib --address "$all" submit "$residuals"
  # The versions this check freezes: a --dir used before already holds some. The freeze's
  # output goes to stderr from a variable, not through `tee /dev/stderr`: tee opens that with
  # O_TRUNC, which wiped a log file stderr was redirected to (2>log, CI, systemd).
  freeze() {
    local out
    out=$(calib "$@") || return
    printf '%s\n' "$out" >&2
    awk 'NR == 1 { print $2 }' <<<"$out"
  }
  first=$(freeze --address "$a" freeze --fingerprint fleetcheck --statistic nominal --eta 0.1 \
    --note "fleet check")
  calib --address "$b" alias --fingerprint fleetcheck production "$first"
  # A watch on the last replica sees the next move, made through the first (LISTEN/NOTIFY).
  calib --address "$b" watch --fingerprint fleetcheck --alias production --count 2 >"$dir/check-watch.txt" &
  watch=$!
  sleep 0.5
  second=$(freeze --address "$a" freeze --fingerprint fleetcheck --statistic nominal --eta 0.05 \
    --note "fleet check 2")
  calib --address "$a" alias --fingerprint fleetcheck production "$second"
  for _ in $(seq 50); do kill -0 "$watch" 2>/dev/null || break; sleep 0.1; done
  if kill -0 "$watch" 2>/dev/null; then
    kill "$watch"; echo "fleet: the watch on $b did not see the alias move made through $a" >&2; exit 1
  fi
  wait "$watch"
  sed 's/^/watch on '"$b"': /' "$dir/check-watch.txt"
  grep -q "^version $second " "$dir/check-watch.txt" ||
    { echo "fleet: the watch on $b did not see version $second" >&2; exit 1; }
  for address in "$a" "$b"; do
    calib --address "$address" get --fingerprint fleetcheck --statistic nominal --eta 0.05 --alias production
  done
  calib --address "$all" versions --fingerprint fleetcheck  # a client given every replica
  echo "fleet: check passed"
  exit 0
fi
# An absolute path: the other shell need not be in the checkout, as build/release/... needed.
cat <<EOF
fleet: try, in another shell:
  source $tokens
  $(realpath -- "$clearcert_bin") calib --insecure --address $all --token \$CLEARCERT_OPERATOR_TOKEN versions --fingerprint F
fleet: Ctrl-C stops the replicas and PostgreSQL
EOF
wait
