// Where a recording's site map is, and the maps of a study loaded once each.
//
// A track file `<dir>/<SITE>/<file>` finds `<SITE>.osm` (Lanelet2), else `<SITE>.net.xml` (a
// SUMO network, as `clearcert simulate` writes it), in — first match wins:
// 1. `maps_dir` when one is given (`--maps DIR`), and nowhere else;
// 2. `<dir>/maps/` — the folder beside the site folders (../shared/data/interaction/maps);
// 3. `<dir>/../maps/` — the dataset's own layout, `recorded_trackfiles/<SITE>/` next to `maps/`.
#pragma once

#include <filesystem>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>

#include "clearcert/replay/lane_map.hpp"

namespace clearcert::replay {

std::optional<std::filesystem::path> find_site_map(const std::filesystem::path& track_file,
                                                   const std::string& site,
                                                   const std::filesystem::path& maps_dir = {});

// Each site's map read on first use (thread-safe), nullptr for a site without one. A malformed
// map throws MapFileError from get().
class SiteMaps {
 public:
  explicit SiteMaps(std::filesystem::path maps_dir = {}) : maps_dir_(std::move(maps_dir)) {}
  std::shared_ptr<const LaneMap> get(const std::filesystem::path& track_file,
                                     const std::string& site);

 private:
  std::filesystem::path maps_dir_;
  std::mutex mutex_;
  std::map<std::filesystem::path, std::shared_ptr<const LaneMap>> loaded_;  // by map file
};

}  // namespace clearcert::replay
