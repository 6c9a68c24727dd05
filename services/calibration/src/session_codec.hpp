// The exact session set of a version as both stores keep it, front-coded: the ids are sorted,
// so each is stored as (length of the prefix shared with the previous id, suffix length,
// suffix), lengths as LEB128 varints. Replay-style ids ("site/file.csv.gz#17") shrink about
// tenfold, which keeps a freeze over a million units to a few megabytes of writes.
#pragma once

#include <string>
#include <string_view>
#include <vector>

namespace clearcert::calibration {

std::string encode_sessions(const std::vector<std::string>& sessions);

// Throws StoreError("<store>: corrupt session set") on bytes encode_sessions cannot make.
std::vector<std::string> decode_sessions(std::string_view blob, std::string_view store);

}  // namespace clearcert::calibration
