#include "clearcert/replay/map_pipeline.hpp"

#include <map>
#include <string>

#include "clearcert/error.hpp"
#include "clearcert/replay/map_lookup.hpp"
#include "clearcert/replay/tracks.hpp"

namespace clearcert::replay {

ReplayConfig resolve_maps(ReplayConfig config, const std::filesystem::path& data_dir) {
  MapConfig& maps = config.scenario.maps;
  if (maps.mode == MapMode::kOff) return config;
  std::map<std::string, bool> found;  // site → has a map
  for (const auto& file : find_track_files(data_dir)) {
    const std::string site = file.parent_path().filename().string();
    if (!found.count(site)) found[site] = find_site_map(file, site, maps.dir).has_value();
  }
  std::string missing;
  std::size_t with_map = 0;
  for (const auto& [site, has] : found) {
    if (has) {
      ++with_map;
    } else {
      missing.append(missing.empty() ? "" : ", ").append(site);
    }
  }
  if (maps.mode == MapMode::kAuto && with_map == 0) {
    maps.mode = MapMode::kOff;
    return config;
  }
  // With --maps DIR the hint says where the maps were looked for, not to give the option.
  const std::string hint = maps.dir.empty() ? "give --maps DIR or --no-maps"
                                            : "put <SITE>.osm or <SITE>.net.xml in " +
                                                  maps.dir.string() + ", or give --no-maps";
  require(missing.empty(), "maps",
          "no map for site(s) " + missing + " (" + std::to_string(with_map) + " of " +
              std::to_string(found.size()) + " sites have one): " + hint);
  maps.mode = MapMode::kOn;
  return config;
}

const char* map_mode_name(MapMode mode) {
  switch (mode) {
    case MapMode::kOff:
      return "off";
    case MapMode::kOn:
      return "on";
    case MapMode::kAuto:
      return "auto";
  }
  return "?";
}

std::optional<MapMode> parse_map_mode(std::string_view name) {
  for (const MapMode m : {MapMode::kOff, MapMode::kOn, MapMode::kAuto}) {
    if (name == map_mode_name(m)) return m;
  }
  return std::nullopt;
}

}  // namespace clearcert::replay
