kind: four-arm single-lane roundabout
netconvert: site.netccfg
additional: vtypes.add.xml
warmup_seconds: 90
# Pipeline note: duarouter copies the vTypes it draws from "mix" into its route output, so
# `sumo --additional-files vtypes.add.xml -r ROUTES` then fails with "Another vehicle type
# (or distribution) with the id 'car' exists". Run duarouter with `--vtype-output /dev/null`
# (or omit --additional-files from the sumo call). Pass each random_trips item as ONE argv element.
random_trips:
  - --period=2.0
  - --binomial=4
  - --fringe-factor=max
  - --min-distance=100
  - --trip-attributes=type="mix" departLane="best" departSpeed="max"
