# Sourced by run-main.sh and demo.sh: which traffic the main job runs on. Sets `data` (a
# directory of track files), `data_kind` (recorded | sumo) and `data_builtin` (set when `data`
# is the built-in world, which the caller generates). CLEARCERT_DATA wins; else the
# recordings beside the checkout (../shared/data/interaction) when present; else the built-in
# SUMO world, generated into $build/world by `clearcert simulate` (and reused while its inputs
# are unchanged).
data_builtin=
if [[ -n ${CLEARCERT_DATA:-} ]]; then
  data=$CLEARCERT_DATA data_kind=recorded
  if [[ -f $data/world.json ]]; then data_kind=sumo; fi
elif [[ -d ../shared/data/interaction ]]; then
  data=../shared/data/interaction data_kind=recorded
else
  data=$build/world data_kind=sumo data_builtin=1
fi
