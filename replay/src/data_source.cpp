#include "clearcert/replay/data_source.hpp"

#include <fstream>
#include <nlohmann/json.hpp>

#include "clearcert/replay/tracks.hpp"

namespace clearcert::replay {

std::string DataSource::describe() const {
  if (!simulated()) return "recorded traffic";
  // A world.json without a version (written by hand, or truncated) must not print "SUMO )".
  const std::string version = sumo_version.empty() ? "version unknown" : sumo_version;
  return "simulated traffic (SUMO " + version +
         (seed ? ", seed " + std::to_string(*seed) : std::string()) + ")";
}

DataSource describe_data(const std::filesystem::path& data_dir) {
  std::error_code ec;
  auto dir = std::filesystem::weakly_canonical(data_dir, ec);
  if (ec) dir = std::filesystem::absolute(data_dir);
  for (; !dir.empty(); dir = dir.parent_path()) {
    const auto manifest = dir / "world.json";
    if (std::filesystem::is_regular_file(manifest)) {
      std::ifstream in(manifest);
      try {
        const auto j = nlohmann::json::parse(in);
        DataSource s;
        s.source = j.at("source").get<std::string>();
        s.sumo_version = j.value("sumo_version", "");
        if (j.contains("seed")) s.seed = j.at("seed").get<std::uint64_t>();
        return s;
      } catch (const nlohmann::json::exception& e) {
        throw TrackFileError(manifest.string(), 0, "world.json", e.what());
      }
    }
    if (dir == dir.parent_path()) break;
  }
  return {};
}

}  // namespace clearcert::replay
