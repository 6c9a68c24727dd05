#include "clearcert/replay/map_lookup.hpp"

#include <system_error>

#include "clearcert/replay/lanelet2_reader.hpp"

namespace clearcert::replay {

std::optional<std::filesystem::path> find_site_map(const std::filesystem::path& track_file,
                                                   const std::string& site,
                                                   const std::filesystem::path& maps_dir) {
  const std::string name = site + ".osm";
  std::error_code ec;
  if (!maps_dir.empty()) {
    const auto file = maps_dir / name;
    if (std::filesystem::is_regular_file(file, ec)) return file;
    return std::nullopt;
  }
  const auto beside = track_file.parent_path().parent_path();
  for (const auto& dir : {beside / "maps", beside.parent_path() / "maps"}) {
    const auto file = dir / name;
    if (std::filesystem::is_regular_file(file, ec)) return file;
  }
  return std::nullopt;
}

std::shared_ptr<const LaneMap> SiteMaps::get(const std::filesystem::path& track_file,
                                             const std::string& site) {
  const auto file = find_site_map(track_file, site, maps_dir_);
  if (!file) return nullptr;
  std::lock_guard lock(mutex_);
  auto& slot = loaded_[*file];
  // Parsing a map takes milliseconds: holding the lock while it runs keeps this simple.
  if (!slot) slot = std::make_shared<const LaneMap>(read_lanelet2_map(*file));
  return slot;
}

}  // namespace clearcert::replay
