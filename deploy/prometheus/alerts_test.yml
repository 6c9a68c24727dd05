# Unit tests of alerts.yml, run with Prometheus' promtool (Debian package prometheus):
#   promtool test rules deploy/prometheus/alerts_test.yml
# and the rules' syntax with `promtool check rules deploy/prometheus/alerts.yml`. Series are
# scraped once a minute; `values: 'a+bxn'` is a, a+b, … for n+1 samples.
rule_files: [alerts.yml]
evaluation_interval: 1m
tests:
  # ClearcertSpoolBackingUp: the oldest unshipped residual ages 60 s a minute from 0 and nothing
  # ships; it has waited more than 30 min from 31 min on, for 5 min at 36 min.
  - interval: 1m
    input_series:
      - series: 'clearcert_spool_oldest_unshipped_age_seconds{job="clearcert-evaluator",instance="car-17"}'
        values: '0+60x120'
      - series: 'clearcert_shipping_errors_total{job="clearcert-evaluator",instance="car-17"}'
        values: '0x120'
    alert_rule_test:
      - eval_time: 30m
        alertname: ClearcertSpoolBackingUp
        exp_alerts: []
      - eval_time: 35m
        alertname: ClearcertSpoolBackingUp
        exp_alerts: []
      - eval_time: 36m
        alertname: ClearcertSpoolBackingUp
        exp_alerts:
          - exp_labels: {job: clearcert-evaluator, instance: car-17, severity: warning}
            exp_annotations: {summary: "evaluator car-17: residuals are not reaching the calibration service"}
      - eval_time: 60m
        alertname: ClearcertShippingFailing
        exp_alerts: []

  # ClearcertShippingFailing: a shipment fails every minute while the backlog stays young
  # (rows still get through between failures): only the failures alert, after 30 min.
  - interval: 1m
    input_series:
      - series: 'clearcert_shipping_errors_total{job="clearcert-evaluator",instance="car-18"}'
        values: '0+1x60'
      - series: 'clearcert_spool_oldest_unshipped_age_seconds{job="clearcert-evaluator",instance="car-18"}'
        values: '5x60'
    alert_rule_test:
      - eval_time: 30m
        alertname: ClearcertShippingFailing
        exp_alerts: []
      - eval_time: 32m
        alertname: ClearcertShippingFailing
        exp_alerts:
          - exp_labels: {job: clearcert-evaluator, instance: car-18, severity: warning}
            exp_annotations: {summary: "evaluator car-18: shipments to the calibration service keep failing"}
      - eval_time: 32m
        alertname: ClearcertSpoolBackingUp
        exp_alerts: []

  # ClearcertEvaluatorNotReady, four evaluators with planners: [] (never ready before a query):
  # parked: never queried, never ready: no alert;
  # late-planner: started before its planner; the planner queries from 20 min on and the
  #   version arrives within a minute: no alert;
  # no-calibration: queried from the start, never ready (no version for its pipelines): alerts;
  # gone-planner: queried for 10 min, never ready, then its planner stopped: the alert ends
  #   10 min after the last query.
  - interval: 1m
    input_series:
      - {series: 'clearcert_evaluator_ready{job="clearcert-evaluator",instance="parked"}', values: '0x60'}
      - {series: 'clearcert_queries_total{job="clearcert-evaluator",instance="parked"}', values: '0x60'}
      - {series: 'clearcert_evaluator_ready{job="clearcert-evaluator",instance="late-planner"}', values: '0x22 1x37'}
      - {series: 'clearcert_queries_total{job="clearcert-evaluator",instance="late-planner"}', values: '0x19 0+10x40'}
      - {series: 'clearcert_evaluator_ready{job="clearcert-evaluator",instance="no-calibration"}', values: '0x60'}
      - {series: 'clearcert_queries_total{job="clearcert-evaluator",instance="no-calibration"}', values: '0+10x60'}
      - {series: 'clearcert_evaluator_ready{job="clearcert-evaluator",instance="gone-planner"}', values: '0x60'}
      - {series: 'clearcert_queries_total{job="clearcert-evaluator",instance="gone-planner"}', values: '0+10x10 100x50'}
    alert_rule_test:
      - eval_time: 4m
        alertname: ClearcertEvaluatorNotReady
        exp_alerts: []
      - eval_time: 8m
        alertname: ClearcertEvaluatorNotReady
        exp_alerts:
          - exp_labels: {job: clearcert-evaluator, instance: no-calibration, severity: warning}
            exp_annotations: {summary: "evaluator no-calibration is queried but not ready (a pipeline has no usable calibration)"}
          - exp_labels: {job: clearcert-evaluator, instance: gone-planner, severity: warning}
            exp_annotations: {summary: "evaluator gone-planner is queried but not ready (a pipeline has no usable calibration)"}
      - eval_time: 40m
        alertname: ClearcertEvaluatorNotReady
        exp_alerts:
          - exp_labels: {job: clearcert-evaluator, instance: no-calibration, severity: warning}
            exp_annotations: {summary: "evaluator no-calibration is queried but not ready (a pipeline has no usable calibration)"}

  # The other rules' labels and annotations.
  - interval: 1m
    input_series:
      - {series: 'clearcert_calibration_rpc_seconds_count{job="clearcert-calibration",instance="cal-a",method="SubmitResiduals",code="UNAVAILABLE"}', values: '0+10x20'}
      - {series: 'clearcert_calibration_rpc_seconds_count{job="clearcert-calibration",instance="cal-a",method="SubmitResiduals",code="OK"}', values: '0+10x20'}
      - {series: 'clearcert_coverage_alarm{job="clearcert-calibration",instance="cal-a",fingerprint="f",alias="production"}', values: '1x20'}
      - {series: 'clearcert_coverage_alarm{job="clearcert-calibration",instance="cal-b",fingerprint="f",alias="production"}', values: '1x20'}
      - {series: 'clearcert_calibration_usable{job="clearcert-evaluator",instance="car",fingerprint="f",statistic="nominal"}', values: '0x20'}
      - {series: 'clearcert_queries_total{job="clearcert-evaluator",instance="car"}', values: '0+100x20'}
      - {series: 'clearcert_queries_rejected_total{job="clearcert-evaluator",instance="car"}', values: '0+50x20'}
      - {series: 'up{job="clearcert-calibration",instance="cal-a"}', values: '0x20'}
      - {series: 'up{job="clearcert-evaluator",instance="car"}', values: '1x20'}
    alert_rule_test:
      - eval_time: 15m
        alertname: ClearcertCalibrationRpcErrors
        exp_alerts:
          - exp_labels: {severity: warning, instance: cal-a, method: SubmitResiduals}
            exp_annotations: {summary: "SubmitResiduals on cal-a: 50% server errors"}
      - eval_time: 15m
        alertname: ClearcertQueriesRejected
        exp_alerts:
          - exp_labels: {severity: warning, instance: car, job: clearcert-evaluator}
            exp_annotations: {summary: "evaluator car: 50% of queries are INVALID_QUERY"}
      - eval_time: 15m
        alertname: ClearcertCalibrationStale
        exp_alerts:
          - exp_labels: {severity: critical, instance: car, job: clearcert-evaluator, fingerprint: f, statistic: nominal}
            exp_annotations: {summary: "evaluator car: pipeline nominal f has no usable calibration"}
      - eval_time: 15m
        alertname: ClearcertCoverageAlarm
        exp_alerts:
          - exp_labels: {severity: critical, fingerprint: f, alias: production}
            exp_annotations: {summary: "production of f: the certificate may no longer cover what the fleet drives; re-calibrate (calib monitor, calib evaluate)"}
      - eval_time: 15m
        alertname: ClearcertCalibrationDown
        exp_alerts:
          - exp_labels: {severity: critical, instance: cal-a, job: clearcert-calibration}
            exp_annotations: {summary: "calibration replica cal-a is not scraped"}
      - eval_time: 15m
        alertname: ClearcertEvaluatorDown
        exp_alerts: []
