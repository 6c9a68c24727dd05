# Sourced by run-main.sh and demo.sh: which traffic the main job runs on. Sets `data` (a
# directory of track files), `data_kind` (recorded | sumo), `data_world` (the world.json of
# simulated traffic) and `data_builtin` (set when `data` is the built-in world, which the
# caller generates). CLEARCERT_DATA wins; else the recordings beside the checkout
# (../shared/data/interaction) when present; else the built-in SUMO world, generated into
# $build/world by `clearcert simulate` (and reused while its inputs are unchanged).
# CLEARCERT_DATA is simulated traffic when a world.json is in it or in a directory above it
# (a site of a world), as `clearcert replay` decides (replay/src/data_source.cpp).
data_builtin= data_world=
if [[ -n ${CLEARCERT_DATA:-} ]]; then
  data=$CLEARCERT_DATA data_kind=recorded
  dir=$(realpath -m -- "$data")
  while :; do
    if [[ -f $dir/world.json ]]; then data_kind=sumo data_world=$dir/world.json; break; fi
    [[ $dir == / ]] && break
    dir=$(dirname -- "$dir")
  done
  unset dir
elif [[ -d ../shared/data/interaction ]]; then
  data=../shared/data/interaction data_kind=recorded
else
  data=$build/world data_kind=sumo data_builtin=1 data_world=$build/world/world.json
fi
