# clearcert-evaluator configuration (docs/evaluator.md explains every key; its "Installing on a
# vehicle" says where each file named here goes).
# Relative paths are resolved against this file's directory. An unknown or repeated key, and an
# unknown log level, are errors.
#
# Edit it together with the calibration service's deploy/calibration.yaml. This copy talks
# plaintext to a development service on loopback; that template serves TLS. TLS on both or on
# neither: against a TLS service set calibration.insecure: false, calibration.root_certificate
# (the CA that signed the service's certificate) and calibration.token (a token whose SHA-256 is
# listed in calibration.yaml's tokens with role vehicle). Otherwise the watch fails, nothing is
# certified (STALE/NO_CALIBRATION) and nothing ships.
log_level: info

# Prometheus metrics over HTTP at /metrics, with the readiness gauge clearcert_evaluator_ready
# (docs/evaluator.md, "Metrics"): host:port, port 0 picks an ephemeral port (see
# --metrics-port-file); empty or absent: no endpoint.
metrics_listen: "127.0.0.1:9465"

# The evaluator's part of the fixed pipeline. The planner's part (proposals, predictor,
# samples, native selector) arrives in every query as its planner_fingerprint; the two make
# the pipeline fingerprint, the same one `clearcert replay` computes for the same settings.
# One pipeline (and one Certificate per query) per planner identity and statistic; each has
# its own fingerprint and its own calibration versions.
pipeline:
  statistics: [nominal, cvar0.30, cvar0.10]
  alpha: 10
  padding: {longitudinal: 0, lateral: 0}
  selector: {kind: safety_gate, gate: 0}

# Planner identities served (planner_fingerprint values), watched from start-up. Empty: any
# identity, up to limits.max_planners, each watched from its first query.
planners: []

dds:
  domain_id: 0
  qos_file: qos/clearcert.xml
  participant_profile: clearcert_participant
  security:
    enabled: false
    # The evaluator's bundle from deploy/dds-security/make-pki.sh (OUT/evaluator/: never
    # OUT/ca/, the CA keys, nor another participant's bundle).
    identity_ca: dds-security/out/evaluator/identity_ca.pem
    identity_certificate: dds-security/out/evaluator/evaluator_cert.pem
    private_key: dds-security/out/evaluator/evaluator_key.pem
    permissions_ca: dds-security/out/evaluator/permissions_ca.pem
    governance: dds-security/out/evaluator/governance.p7s
    permissions: dds-security/out/evaluator/evaluator_permissions.p7s

# A query holding more than this is answered with INVALID_QUERY.
limits:
  max_candidates: 64
  max_steps: 101
  max_agents: 32
  max_samples: 128
  max_planners: 8
  planner_idle_seconds: 300   # an identity not in planners: that has not queried this long frees its slot

calibration:
  enabled: true             # false: nothing certified (NO_CALIBRATION), no residual spooled
  address: 127.0.0.1:50051
  insecure: true            # loopback development only; use root_certificate + token on vehicles
  # The CA of the service's certificate: ca.crt of deploy/certs/make-dev-certs.sh, installed as
  # /etc/clearcert/certs/ca.crt. Missing or unreadable: an invalid configuration (exit 2).
  # root_certificate: certs/ca.crt
  token: ""
  alias: production
  eta: 0.10
  rho: 0.0
  stale_after_seconds: 60   # stream lost longer than this ⇒ STALE_CALIBRATION, nothing certified; ≤ 86400
  reconnect_seconds: 1      # ≤ 3600

spool:
  path: /var/lib/clearcert/evaluator-spool.sqlite
  batch_size: 500
  linger_seconds: 10        # a shipment waits up to this long for batch_size rows (0: at once)
  retry_seconds: 1          # ≤ 3600
  keep_shipped: 100000

pending:
  capacity: 10000
  ttl_seconds: 60
