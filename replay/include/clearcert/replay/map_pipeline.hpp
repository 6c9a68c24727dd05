// Which planner a study runs: the map-aware one when maps are found, else the map-less one.
#pragma once

#include <filesystem>
#include <optional>
#include <string_view>

#include "clearcert/replay/config.hpp"

namespace clearcert::replay {

// `config` with scenario.maps.mode resolved for the track files under `data_dir`: kOff stays;
// kAuto becomes kOn when every site has a map (find_site_map) and kOff when none has; kOn (and
// kAuto with maps for some sites only) requires a map for every site, else InvalidArgument
// ("maps", "no map for site(s) ...: give --maps DIR or --no-maps").
ReplayConfig resolve_maps(ReplayConfig config, const std::filesystem::path& data_dir);

const char* map_mode_name(MapMode mode);  // "off", "on", "auto"
std::optional<MapMode> parse_map_mode(std::string_view name);

}  // namespace clearcert::replay
