kind: three-lane highway with on-ramp merge (acceleration lane) and off-ramp (weaving)
netconvert: site.netccfg
additional: vtypes.add.xml
warmup_seconds: 60
# -L weights origins/destinations by lane count: mainline (3 lanes) vs ramps (1 lane) = 3:1
# Pipeline note: duarouter copies the vTypes it draws from "mix" into its route output, so
# `sumo --additional-files vtypes.add.xml -r ROUTES` then fails with "Another vehicle type
# (or distribution) with the id 'car' exists". Run duarouter with `--vtype-output /dev/null`
# (or omit --additional-files from the sumo call). Pass each random_trips item as ONE argv element.
random_trips:
  - --period=1.2
  - --binomial=4
  - --fringe-factor=max
  - --min-distance=100
  - -L
  - --trip-attributes=type="mix" departLane="best" departSpeed="max"
