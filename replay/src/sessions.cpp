#include "clearcert/replay/sessions.hpp"

#include <cmath>

namespace clearcert::replay {
namespace {

std::int64_t frames_of(double seconds, const Recording& recording) {
  return static_cast<std::int64_t>(std::llround(seconds / recording.frame_seconds));
}

}  // namespace

std::string session_mode_name(SessionMode mode) {
  return mode == SessionMode::kPerRecording ? "per-recording" : "fixed";
}

std::optional<SessionMode> parse_session_mode(std::string_view name) {
  if (name == "fixed") return SessionMode::kFixedLength;
  if (name == "per-recording") return SessionMode::kPerRecording;
  return std::nullopt;
}

std::vector<Session> split_recording(const Recording& recording, const SessionConfig& config) {
  std::vector<Session> out;
  if (recording.last_frame < recording.first_frame) return out;
  if (config.mode == SessionMode::kPerRecording) {
    // A recording too short for a slot still is a session; it just has no window.
    out.push_back(
        {recording.id() + "#0", recording.site, 0, recording.first_frame, recording.last_frame});
    return out;
  }
  const std::int64_t length = frames_of(config.session_seconds, recording);
  if (length <= 0) return out;
  for (std::uint32_t i = 0;; ++i) {
    const std::int64_t first = recording.first_frame + length * i;
    const std::int64_t last = first + length - 1;
    if (last > recording.last_frame) break;
    out.push_back({recording.id() + "#" + std::to_string(i), recording.site, i, first, last});
  }
  return out;
}

std::vector<std::int64_t> slot_frames(const Session& session, const Recording& recording,
                                      const SessionConfig& config) {
  const std::int64_t history = frames_of(config.history_seconds, recording);
  const std::int64_t horizon = frames_of(config.horizon_seconds, recording);
  const std::int64_t slot = std::max<std::int64_t>(1, frames_of(config.slot_seconds, recording));
  std::vector<std::int64_t> out;
  for (std::int64_t p = session.first_frame + history; p + horizon <= session.last_frame;
       p += slot) {
    out.push_back(p);
  }
  return out;
}

}  // namespace clearcert::replay
