// Sessions and planning windows: the exchangeability units of the study and the queries in them.
//
// In the default mode (kFixedLength) a session is a disjoint, complete segment of
// `session_seconds` (default 30 s) of one recording; a trailing partial segment is not a
// session. In kPerRecording mode (datasets of short scenes) the whole recording is one session,
// whatever its length, and `session_seconds` is ignored. The id is stable across runs and
// machines: "SITE/FILE#i" for the i-th segment (0-based), e.g.
// "DR_USA_Roundabout_FT/vehicle_tracks_015.csv.gz#3"; a per-recording session is "#0".
//
// Planning times inside a session lie on a 1 s grid: slot w plans at the session's first frame
// + history + w seconds, for every w whose history and horizon both stay inside the session
// (so no two sessions share a logged frame). By default a session contributes one window (the
// first slot with an eligible query, see scenario.hpp); with `every_second` it contributes
// every slot with an eligible query, and its unit score is the maximum over them.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "clearcert/replay/tracks.hpp"

namespace clearcert::replay {

enum class SessionMode {
  kFixedLength,   // complete `session_seconds` segments (the paper's protocol)
  kPerRecording,  // each recording is one session
};

// "fixed" / "per-recording": the spelling of --sessions and of config.scenario.sessions.mode.
std::string session_mode_name(SessionMode mode);
// nullopt for any other name; the caller names the setting in its error.
std::optional<SessionMode> parse_session_mode(std::string_view name);

struct SessionConfig {
  SessionMode mode = SessionMode::kFixedLength;
  double session_seconds = 30.0;  // kFixedLength only
  double history_seconds = 1.0;   // past the predictor and the eligibility rule may read
  double horizon_seconds = 4.0;   // 41 poses at 0.1 s
  double slot_seconds = 1.0;      // spacing of candidate planning times
  bool every_second = false;      // all eligible slots instead of the first one
};

struct Session {
  std::string id;  // "SITE/FILE#i"
  std::string site;
  std::uint32_t index = 0;
  std::int64_t first_frame = 0;  // inclusive
  std::int64_t last_frame = 0;   // inclusive
};

// The sessions of a recording, in time order: its complete segments, or (kPerRecording) the
// recording [first_frame, last_frame] as session 0 even when it is too short for any slot.
std::vector<Session> split_recording(const Recording& recording, const SessionConfig& config);

// Planning frame of each slot of a session, in slot order (slot w = element w).
std::vector<std::int64_t> slot_frames(const Session& session, const Recording& recording,
                                      const SessionConfig& config);

}  // namespace clearcert::replay
