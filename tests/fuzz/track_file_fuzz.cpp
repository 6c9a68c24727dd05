// Fuzzes the track-file parser: any bytes either parse into a recording that keeps the
// loader's promises (finite poses, positive boxes, strictly increasing time per track, a frame
// index that matches the tracks) or throw TrackFileError — never crash, hang or leak.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "clearcert/replay/sessions.hpp"
#include "clearcert/replay/tracks.hpp"

namespace {

void require(bool ok) {
  if (!ok) std::abort();  // a broken promise is a finding, like a crash
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace clearcert::replay;
  if (size == 0) return 0;
  const LoadOptions options{.skip_bad_tracks = (data[0] & 1) != 0};
  const std::string_view text(reinterpret_cast<const char*>(data) + 1, size - 1);
  Recording rec;
  try {
    rec = parse_recording(text, "SITE", "fuzz.csv", "fuzz.csv", options);
  } catch (const TrackFileError&) {
    return 0;
  }
  std::size_t rows = 0;
  for (const Track& t : rec.tracks) {
    require(t.box.length > 0 && t.box.width > 0 && t.box.length <= clearcert::kMaxBoxSize &&
            t.box.width <= clearcert::kMaxBoxSize);
    require(!t.states.empty());
    for (std::size_t i = 0; i < t.states.size(); ++i) {
      const TrackState& s = t.states[i];
      require(clearcert::is_valid(s.pose) && std::isfinite(s.vx) && std::isfinite(s.vy) &&
              std::isfinite(s.time));
      require(s.frame >= rec.first_frame && s.frame <= rec.last_frame);
      if (i > 0) require(s.time > t.states[i - 1].time && s.frame > t.states[i - 1].frame);
      require(t.at_frame(s.frame) == &s);
    }
    rows += t.states.size();
  }
  require(rows == rec.rows);
  std::size_t indexed = 0;
  for (std::int64_t f = rec.first_frame; f <= rec.last_frame && !rec.tracks.empty(); ++f) {
    for (const auto i : rec.present(f)) {
      require(i < rec.tracks.size() && rec.tracks[i].at_frame(f) != nullptr);
      ++indexed;
    }
  }
  require(indexed == rows);
  // Sessions and slots on whatever survived.
  for (const Session& s : split_recording(rec, {})) {
    for (const auto p : slot_frames(s, rec, {})) require(p >= s.first_frame && p <= s.last_frame);
  }
  return 0;
}
