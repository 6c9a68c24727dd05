# clearcert-calibration configuration (docs/calibration-service.md).
#   clearcert-calibration --config deploy/calibration.yaml
# Relative paths are resolved against this file's directory.
# Every key is checked: a key this file does not document, a key set twice or a section written
# as a single value stops the server with an error naming it (exit 2).
#
# Edit it together with the evaluators' deploy/evaluator.yaml. This template serves TLS; the
# shipped evaluator.yaml talks plaintext to a loopback development service. TLS on both or on
# neither: with TLS here every evaluator sets calibration.insecure: false and
# calibration.root_certificate (the CA of tls.certificate: make-dev-certs.sh's ca.crt), and each
# vehicle's calibration.token is a token whose SHA-256 is listed under tokens with role vehicle.
# Otherwise the evaluators' watches fail and they certify nothing.

# host:port to listen on; port 0 picks an ephemeral port (see --port-file).
listen: "0.0.0.0:50051"

# Prometheus metrics over HTTP at /metrics (docs/calibration-service.md, "Metrics"): host:port,
# port 0 picks an ephemeral port (see --metrics-port-file); empty or absent: no endpoint.
metrics_listen: "127.0.0.1:9464"

# The SQLite database (WAL mode; keep it on a local disk, not NFS), or, for several servers
# sharing one store, a PostgreSQL URI: "postgresql://calibration@db.internal:5432/clearcert".
# A URI must not hold a password: database_password_file names a libpq password file
# (~/.pgpass format, mode 0600); without it libpq looks up PGPASSFILE / ~/.pgpass.
database: "/var/lib/clearcert/calibration.db"
# database_password_file: "/etc/clearcert/pgpass"
# PostgreSQL only: connections this server keeps to the database, shared by its calls (default
# 4; the change listener holds one more). Every replica holds this many: keep the sum under the
# server's max_connections.
# database_connections: 4
# SubmitResiduals batches stored at once (default 16, [1, 1024]); the others wait, parsed, for
# a worker. On PostgreSQL, workers beyond database_connections only wait for a connection:
# raise both together.
# ingest_workers: 16

# TLS certificate chain and private key (PEM). deploy/certs/make-dev-certs.sh makes a
# development CA and server certificate; production certificates come from the fleet PKI.
tls:
  certificate: "/etc/clearcert/certs/server.crt"
  key: "/etc/clearcert/certs/server.key"

# Plaintext gRPC instead of TLS: local development only (or pass --insecure).
insecure: false

# Bearer tokens, stored only as SHA-256 hex of the token:
#   printf %s "$TOKEN" | sha256sum
# role vehicle: SubmitResiduals, GetCalibration, ListVersions, WatchCalibration
# role operator: all of those, and FreezeVersion, SetAlias, EvaluateVersion, GetMonitor,
#   WatchMonitor
# Rotation: add the new hash, roll the token out, remove the old hash, restart.
tokens:
  - name: fleet-vehicles
    role: vehicle
    sha256: "0000000000000000000000000000000000000000000000000000000000000000"
  - name: calibration-operators
    role: operator
    sha256: "1111111111111111111111111111111111111111111111111111111111111111"

limits:
  # Largest request accepted (bytes); larger ones get RESOURCE_EXHAUSTED, nothing stored.
  max_message_bytes: 8388608
  # Most records in one SubmitResiduals; more gets INVALID_ARGUMENT, nothing stored.
  max_batch_records: 10000

# Raw residual windows of a session are deleted this many days after the UTC day its first
# window arrived (0: never). Versions, their q̂ and session sets, and the per-session summaries
# stay, so freezes and GetCalibration are unaffected (docs/calibration-service.md, "Retention").
# SQLite deletes the rows; PostgreSQL drops the day's partition of `residual_windows` (the
# table under the `residuals` view).
retention_days: 0

# The coverage monitor and its drift alarm (docs/calibration-service.md, "Coverage monitor"):
# for each alias listed, on every fingerprint where it is set, coverage of the version it points
# to on the sessions begun after its freeze, and a conformal test martingale that raises the
# alarm (clearcert_coverage_alarm = 1) at 1/delta. Absent or no aliases: off.
monitor:
  aliases: [production]
  delta: 0.01            # P(a false alarm, ever) <= delta; fixed per version when it starts
  jump_rate: 0.01        # the test martingale's jump rate J in (0, 1) (Simple Jumper)
  rho: 0                 # certification margin >= 0 of the certificate-rate counts
  quiet_seconds: 60      # a session becomes a unit once no window came for this long
  interval_seconds: 5
  canary_sessions: 0     # > 0: on an alarm, freeze a candidate from the latest N units -> canary

log:
  level: info  # trace, debug, info, warn, error, critical or off; another name is an error
