// The boxes of SUMO vehicle types, read from an additional file's <vType> elements (also those
// inside a <vTypeDistribution>). Every vType must state its length and width: the recording's
// boxes come from them, and SUMO's implicit defaults would silently decide the geometry.
#pragma once

#include <filesystem>
#include <map>
#include <string>

#include "clearcert/geometry.hpp"

namespace clearcert::sumo {

// vType id -> box. Throws InvalidArgument naming the file, the vType and the attribute.
std::map<std::string, Box> load_vehicle_types(const std::filesystem::path& additional_file);

}  // namespace clearcert::sumo
