// A SUMO network (`.net.xml`) read into the same LaneMap as a Lanelet2 map, so that simulated
// and recorded traffic are planned on by the same code (issue 13).
//
// Every lane of a normal or internal edge that passenger cars may use becomes a lanelet: its
// boundaries are its centre shape offset by ± width/2 (SUMO's default width 3.2 m when none is
// given), its speed limit the lane's `speed`. Topology is handed to LaneMap as shared points,
// as a Lanelet2 map would: lane i + 1 of an edge (to the left of lane i) takes lane i's left
// boundary as its right one, and each `<connection>` (from lane → its `via` internal lane, or →
// the target lane) makes the end points of the one the start points of the other. Coordinates
// are SUMO's network coordinates, the x, y `clearcert simulate` writes into its tracks.
//
// A malformed network throws MapFileError naming the file, the element (`lane E_in_0`,
// `connection E_in→N_out`, the XML line) and the reason.
#pragma once

#include <filesystem>
#include <string>
#include <string_view>

#include "clearcert/replay/lane_map.hpp"
#include "clearcert/replay/lanelet2_reader.hpp"

namespace clearcert::replay {

LaneMap read_sumo_net(const std::filesystem::path& file);
LaneMap parse_sumo_net(std::string_view xml, const std::string& name);

}  // namespace clearcert::replay
