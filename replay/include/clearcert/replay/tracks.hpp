// INTERACTION track files: the recorded traffic the replay study runs on.
//
// A track file is a CSV (optionally gzip-compressed, read through zlib) with the header
// `track_id,frame_id,timestamp_ms,agent_type,x,y,vx,vy,psi_rad,length,width` (columns found by
// name, any order, extra columns ignored, CRLF accepted). One file is one recording at 10 Hz;
// x, y in metres in the site's frame, psi_rad the heading, length/width the box.
//
// Malformed input — a missing column, a short row, a non-numeric or non-finite field, a
// non-positive length or width, time not increasing within a track — throws TrackFileError
// naming the file, the line and the field. With `skip_bad_tracks` the offending track is
// dropped instead (all of its rows, wherever they are in the file) and counted.
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "clearcert/geometry.hpp"

namespace clearcert::replay {

class TrackFileError : public std::runtime_error {
 public:
  TrackFileError(std::string file, std::size_t line, std::string field, std::string reason);
  const std::string& file() const noexcept { return file_; }
  std::size_t line() const noexcept { return line_; }  // 1-based; 0 = the file as a whole
  const std::string& field() const noexcept { return field_; }
  const std::string& reason() const noexcept { return reason_; }

 private:
  std::string file_;
  std::size_t line_;
  std::string field_;
  std::string reason_;
};

// One logged state of one agent.
struct TrackState {
  std::int64_t frame = 0;
  double time = 0;  // seconds (timestamp_ms / 1000)
  Pose pose{};      // x, y, psi_rad
  double vx = 0;
  double vy = 0;
};

// One agent's track: consecutive states in increasing time (frames may have gaps).
struct Track {
  std::int64_t id = 0;
  std::string agent_type;
  Box box{};  // from the track's first row
  std::vector<TrackState> states;

  // The state logged at `frame`, or nullptr.
  const TrackState* at_frame(std::int64_t frame) const;
};

// The frame period of every recording the loader reads (10 Hz: it rejects a row whose
// timestamp is off that grid).
inline constexpr double kFrameSeconds = 0.1;

// A recording: one track file. Tracks are sorted by id; `frames[f - first_frame]` lists the
// indices (into `tracks`) of the tracks present at frame f.
struct Recording {
  std::string site;  // parent directory name, e.g. "DR_USA_Roundabout_FT"
  std::string file;  // file name, e.g. "vehicle_tracks_015.csv.gz"
  std::vector<Track> tracks;
  std::int64_t first_frame = 0;
  std::int64_t last_frame = -1;
  double frame_seconds = kFrameSeconds;
  std::vector<std::vector<std::uint32_t>> frames;
  std::size_t rows = 0;            // data rows kept
  std::size_t skipped_tracks = 0;  // tracks dropped as malformed (skip_bad_tracks)
  std::size_t skipped_rows = 0;    // their rows

  // "SITE/FILE": the recording's stable id.
  std::string id() const { return site + "/" + file; }
  // Indices of the tracks present at `frame` (empty outside [first_frame, last_frame]).
  const std::vector<std::uint32_t>& present(std::int64_t frame) const;
  const Track* find(std::int64_t track_id) const;
};

struct LoadOptions {
  bool skip_bad_tracks = false;
};

// Reads one `.csv` or `.csv.gz` track file. `site` defaults to the parent directory's name.
// Throws TrackFileError for unreadable or malformed input (see above).
Recording load_recording(const std::filesystem::path& file, const LoadOptions& options = {});

// The same from the decompressed text of a track file already in memory; errors name `name`.
Recording parse_recording(std::string_view text, const std::string& site, const std::string& file,
                          const std::string& name, const LoadOptions& options = {});

// Every `*.csv` / `*.csv.gz` track file under `data_dir` (recursively), sorted by path, so the
// order is the same on every machine. Throws TrackFileError when the directory does not exist
// or holds no track file.
std::vector<std::filesystem::path> find_track_files(const std::filesystem::path& data_dir);

}  // namespace clearcert::replay
