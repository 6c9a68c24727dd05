#include "clearcert/replay/map_lookup.hpp"

#include <system_error>
#include <vector>

#include "clearcert/replay/lanelet2_reader.hpp"
#include "clearcert/replay/sumo_net_reader.hpp"

namespace clearcert::replay {

std::optional<std::filesystem::path> find_site_map(const std::filesystem::path& track_file,
                                                   const std::string& site,
                                                   const std::filesystem::path& maps_dir) {
  std::error_code ec;
  const auto beside = track_file.parent_path().parent_path();
  const std::vector<std::filesystem::path> dirs =
      maps_dir.empty() ? std::vector{beside / "maps", beside.parent_path() / "maps"}
                       : std::vector{maps_dir};
  for (const auto& dir : dirs) {
    for (const char* extension : {".osm", ".net.xml"}) {
      const auto file = dir / (site + extension);
      if (std::filesystem::is_regular_file(file, ec)) return file;
    }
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
  if (!slot) {
    const std::string name = file->filename().string();
    const bool sumo = name.size() > 8 && name.ends_with(".net.xml");
    slot = std::make_shared<const LaneMap>(sumo ? read_sumo_net(*file) : read_lanelet2_map(*file));
  }
  return slot;
}

}  // namespace clearcert::replay
