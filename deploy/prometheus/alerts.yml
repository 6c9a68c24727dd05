# Example Prometheus alert rules for clearcert (docs/calibration-service.md and
# docs/evaluator.md, "Metrics"). Job names are examples: scrape clearcert-calibration's
# metrics_listen as job "clearcert-calibration" and each evaluator's as "clearcert-evaluator".
# Thresholds are starting points; tune them to the fleet. alerts_test.yml tests each rule, with
# Prometheus' promtool (Debian package prometheus), from the checkout:
#   promtool check rules deploy/prometheus/alerts.yml
#   promtool test rules deploy/prometheus/alerts_test.yml
# Run both again after changing a rule.
groups:
  - name: clearcert-calibration
    rules:
      - alert: ClearcertCalibrationDown
        expr: up{job="clearcert-calibration"} == 0
        for: 2m
        labels: {severity: critical}
        annotations:
          summary: "calibration replica {{ $labels.instance }} is not scraped"
      - alert: ClearcertCalibrationStoreDown
        expr: clearcert_calibration_store_up == 0
        for: 1m
        labels: {severity: critical}
        annotations:
          summary: "calibration replica {{ $labels.instance }} cannot reach its store (NOT_SERVING)"
      - alert: ClearcertCalibrationRpcErrors
        # Server-side failures; INVALID_ARGUMENT / NOT_FOUND are the callers' and are left out.
        expr: |
          sum by (instance, method) (rate(clearcert_calibration_rpc_seconds_count{code=~"INTERNAL|UNAVAILABLE|UNKNOWN|DATA_LOSS"}[5m]))
            / sum by (instance, method) (rate(clearcert_calibration_rpc_seconds_count[5m])) > 0.05
        for: 10m
        labels: {severity: warning}
        annotations:
          summary: "{{ $labels.method }} on {{ $labels.instance }}: {{ $value | humanizePercentage }} server errors"
      - alert: ClearcertCoverageAlarm
        # The coverage monitor's drift alarm (docs/calibration-service.md, "Coverage monitor"):
        # sessions since the version's freeze are not exchangeable with its calibration
        # sessions (false alarm probability <= delta). Max over replicas: each exports its view.
        expr: max by (fingerprint, alias) (clearcert_coverage_alarm) == 1
        labels: {severity: critical}
        annotations:
          summary: "{{ $labels.alias }} of {{ $labels.fingerprint }}: the certificate may no longer cover what the fleet drives; re-calibrate (calib monitor, calib evaluate)"
  - name: clearcert-evaluator
    rules:
      - alert: ClearcertEvaluatorDown
        expr: up{job="clearcert-evaluator"} == 0
        for: 2m
        labels: {severity: critical}
        annotations:
          summary: "evaluator {{ $labels.instance }} is not scraped"
      - alert: ClearcertEvaluatorNotReady
        # Not ready while planners query it. With planners: [] (the shipped evaluator.yaml) an
        # evaluator turns ready only after a planner's first query (docs/evaluator.md,
        # "Readiness"), so a parked vehicle, or one whose evaluator started before its planner,
        # is not ready and is not a fault: only one that has been queried in the last 10 min
        # counts. Queried and still not ready after 5 min: its calibration did not arrive.
        expr: |
          clearcert_evaluator_ready == 0
            and on (job, instance) increase(clearcert_queries_total[10m]) > 0
        for: 5m
        labels: {severity: warning}
        annotations:
          summary: "evaluator {{ $labels.instance }} is queried but not ready (a pipeline has no usable calibration)"
      - alert: ClearcertSpoolBackingUp
        # The oldest residual not shipped has waited more than 30 min, and still does 5 min on
        # (one scrape cannot fire it): fires at 35 min of backlog. The age carries its own
        # threshold, so `for` only rides out a stray sample; a `for` of 30 min on top of
        # `> 1800` fired only at 60 min.
        expr: clearcert_spool_oldest_unshipped_age_seconds > 1800
        for: 5m
        labels: {severity: warning}
        annotations:
          summary: "evaluator {{ $labels.instance }}: residuals are not reaching the calibration service"
      - alert: ClearcertShippingFailing
        # Shipments have failed in every 10-min window for 30 min, whether or not some rows
        # got through meanwhile (a failed shipment is retried; docs/evaluator.md, "Metrics").
        expr: rate(clearcert_shipping_errors_total[10m]) > 0
        for: 30m
        labels: {severity: warning}
        annotations:
          summary: "evaluator {{ $labels.instance }}: shipments to the calibration service keep failing"
      - alert: ClearcertCalibrationStale
        # The certificates of a pipeline are NO/STALE_CALIBRATION: nothing is certified.
        expr: clearcert_calibration_usable == 0
        for: 10m
        labels: {severity: critical}
        annotations:
          summary: "evaluator {{ $labels.instance }}: pipeline {{ $labels.statistic }} {{ $labels.fingerprint }} has no usable calibration"
      - alert: ClearcertCalibrationOld
        # The version in use was frozen long ago: is a newer calibration due?
        expr: clearcert_calibration_age_seconds > 30 * 86400
        for: 1h
        labels: {severity: info}
        annotations:
          summary: "pipeline {{ $labels.statistic }} on {{ $labels.instance }} uses a version {{ $value | humanizeDuration }} old"
      - alert: ClearcertQueriesRejected
        expr: rate(clearcert_queries_rejected_total[10m]) / rate(clearcert_queries_total[10m]) > 0.01
        for: 10m
        labels: {severity: warning}
        annotations:
          summary: "evaluator {{ $labels.instance }}: {{ $value | humanizePercentage }} of queries are INVALID_QUERY"
