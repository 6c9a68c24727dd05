// Where a data directory's traffic comes from, so that every output made from simulated traffic
// says so. A world written by `clearcert simulate` holds a world.json (source "sumo", SUMO's
// version, the seed); a data directory is simulated when it, or a directory above it (a site of
// a world), holds one. Anything else is recorded traffic.
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>

namespace clearcert::replay {

struct DataSource {
  std::string source = "recordings";  // or "sumo"
  std::string sumo_version;           // "sumo" only
  std::optional<std::uint64_t> seed;  // "sumo" only
  bool simulated() const { return source == "sumo"; }
  // "recorded traffic" or "simulated traffic (SUMO 1.15.0, seed 1)".
  std::string describe() const;
};

// Throws TrackFileError when a world.json is there but unreadable.
DataSource describe_data(const std::filesystem::path& data_dir);

}  // namespace clearcert::replay
