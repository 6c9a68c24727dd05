#include "clearcert/replay/tracks.hpp"

#include <zlib.h>

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <map>
#include <memory>
#include <string_view>

namespace clearcert::replay {
namespace {

std::string describe(const std::string& file, std::size_t line, const std::string& field,
                     const std::string& reason) {
  std::string out = file;
  if (line > 0) {
    out += ':';
    out += std::to_string(line);
  }
  if (!field.empty()) {
    out += ": ";
    out += field;
  }
  out += ": ";
  out += reason;
  return out;
}

// Concatenation without `const char* + std::string` (which trips GCC 12's -Wrestrict).
std::string cat(std::initializer_list<std::string_view> parts) {
  std::string out;
  for (std::string_view p : parts) out.append(p);
  return out;
}

// The whole file, decompressed. gzread reads plain files transparently, so `.csv` and
// `.csv.gz` share this path.
std::string read_all(const std::filesystem::path& path) {
  struct Closer {
    void operator()(gzFile f) const { gzclose(f); }
  };
  std::unique_ptr<gzFile_s, Closer> file(gzopen(path.c_str(), "rb"));
  if (!file) throw TrackFileError(path.string(), 0, "", "cannot open");
  gzbuffer(file.get(), 1 << 17);
  std::string out;
  std::array<char, 1 << 16> buffer{};
  for (;;) {
    const int n = gzread(file.get(), buffer.data(), static_cast<unsigned>(buffer.size()));
    if (n < 0) throw TrackFileError(path.string(), 0, "", "read error (corrupt gzip?)");
    if (n == 0) break;
    out.append(buffer.data(), static_cast<std::size_t>(n));
  }
  // A gzip file cut short (a truncated copy or download) decompresses to a shorter, valid
  // looking recording; only zlib's state says the stream never reached its end.
  int status = Z_OK;
  const char* message = gzerror(file.get(), &status);
  if (status != Z_OK) {
    // zlib heads its message with the file's name, which TrackFileError already gives.
    std::string_view why = message ? message : "";
    const std::string prefix = path.string() + ": ";
    if (why.starts_with(prefix)) why.remove_prefix(prefix.size());
    throw TrackFileError(path.string(), 0, "", cat({"truncated or corrupt gzip: ", why}));
  }
  return out;
}

// ≈ 2.8 h at 10 Hz: beyond any recording of the formats we read (minutes each), and small
// enough that the frame index (one entry per frame of the span) stays a few megabytes.
constexpr std::int64_t kMaxFrame = 99'999;

// 1 km/s: seven times the fastest road vehicle, so no real track reaches it, while a unit error
// (mm/s read as m/s) or garbage does. Unbounded, a velocity reached the core only as a predicted
// pose beyond ±1e9 m, named by the core's field and no file or line.
constexpr double kMaxSpeed = 1'000;

// The frame period the replay assumes (Recording::frame_seconds, 10 Hz), in the file's unit.
constexpr double kFrameMs = 100;
// Timestamps are whole milliseconds; a row off by more is another frame period.
constexpr double kTimestampToleranceMs = 1;

enum Column { kTrack, kFrame, kTimestamp, kType, kX, kY, kVx, kVy, kPsi, kLength, kWidth, kCount };
constexpr std::array<std::string_view, kCount> kNames{
    "track_id", "frame_id", "timestamp_ms", "agent_type", "x",    "y",
    "vx",       "vy",       "psi_rad",      "length",     "width"};

// A row error; `track` is set when the track id itself could be read.
struct RowError {
  std::string field;
  std::string reason;
};

template <typename T>
bool parse_number(std::string_view text, T& value) {
  while (!text.empty() && text.front() == ' ') text.remove_prefix(1);
  while (!text.empty() && text.back() == ' ') text.remove_suffix(1);
  if (text.empty()) return false;
  const char* end = text.data() + text.size();
  auto [ptr, ec] = std::from_chars(text.data(), end, value);
  return ec == std::errc() && ptr == end;
}

void split_fields(std::string_view line, std::vector<std::string_view>& fields) {
  fields.clear();
  std::size_t start = 0;
  for (;;) {
    const std::size_t comma = line.find(',', start);
    if (comma == std::string_view::npos) {
      fields.push_back(line.substr(start));
      return;
    }
    fields.push_back(line.substr(start, comma - start));
    start = comma + 1;
  }
}

struct PendingTrack {
  Track track;
  std::size_t rows = 0;
  bool bad = false;
};

}  // namespace

TrackFileError::TrackFileError(std::string file, std::size_t line, std::string field,
                               std::string reason)
    : std::runtime_error(describe(file, line, field, reason)),
      file_(std::move(file)),
      line_(line),
      field_(std::move(field)),
      reason_(std::move(reason)) {}

const TrackState* Track::at_frame(std::int64_t frame) const {
  auto it = std::lower_bound(states.begin(), states.end(), frame,
                             [](const TrackState& s, std::int64_t f) { return s.frame < f; });
  return it != states.end() && it->frame == frame ? &*it : nullptr;
}

const std::vector<std::uint32_t>& Recording::present(std::int64_t frame) const {
  static const std::vector<std::uint32_t> kNone;
  if (frame < first_frame || frame > last_frame) return kNone;
  return frames[static_cast<std::size_t>(frame - first_frame)];
}

const Track* Recording::find(std::int64_t track_id) const {
  auto it = std::lower_bound(tracks.begin(), tracks.end(), track_id,
                             [](const Track& t, std::int64_t id) { return t.id < id; });
  return it != tracks.end() && it->id == track_id ? &*it : nullptr;
}

Recording load_recording(const std::filesystem::path& path, const LoadOptions& options) {
  return parse_recording(read_all(path), path.parent_path().filename().string(),
                         path.filename().string(), path.string(), options);
}

Recording parse_recording(std::string_view text, const std::string& site, const std::string& file,
                          const std::string& name, const LoadOptions& options) {
  Recording rec;
  rec.file = file;
  rec.site = site;

  std::size_t pos = 0;
  std::size_t line_no = 0;
  auto next_line = [&](std::string_view& line) {
    if (pos >= text.size()) return false;
    std::size_t end = text.find('\n', pos);
    if (end == std::string::npos) end = text.size();
    line = std::string_view(text).substr(pos, end - pos);
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    pos = end + 1;
    ++line_no;
    return true;
  };

  std::string_view line;
  if (!next_line(line)) throw TrackFileError(name, 0, "", "empty file (no header)");
  // A byte-order mark (spreadsheet exports write one) would hide the first column's name.
  if (line.starts_with("\xEF\xBB\xBF")) line.remove_prefix(3);
  std::vector<std::string_view> fields;
  split_fields(line, fields);
  std::array<std::size_t, kCount> column{};
  std::size_t needed = 0;
  for (std::size_t c = 0; c < kCount; ++c) {
    auto it = std::find(fields.begin(), fields.end(), kNames[c]);
    if (it == fields.end()) {
      throw TrackFileError(name, 1, std::string(kNames[c]), "missing column in the header");
    }
    if (std::find(it + 1, fields.end(), kNames[c]) != fields.end()) {
      throw TrackFileError(name, 1, std::string(kNames[c]),
                           "appears twice in the header: which one holds the values?");
    }
    column[c] = static_cast<std::size_t>(it - fields.begin());
    needed = std::max(needed, column[c] + 1);
  }

  std::map<std::int64_t, PendingTrack> pending;
  std::size_t orphan_rows = 0;
  while (next_line(line)) {
    if (line.empty()) continue;
    split_fields(line, fields);
    std::int64_t track_id = 0;
    const bool have_id =
        fields.size() > column[kTrack] && parse_number(fields[column[kTrack]], track_id);
    PendingTrack* track = have_id ? &pending[track_id] : nullptr;
    if (track && track->bad) {
      ++track->rows;
      continue;
    }
    auto fail = [&](std::string field, std::string reason) {
      if (!options.skip_bad_tracks) throw TrackFileError(name, line_no, field, reason);
      if (track) {
        track->bad = true;
        ++track->rows;
      } else {
        ++orphan_rows;
      }
    };
    if (fields.size() < needed) {
      fail("", cat({"row has ", std::to_string(fields.size()), " fields, expected at least ",
                    std::to_string(needed)}));
      continue;
    }
    if (!have_id) {
      fail("track_id", cat({"not an integer: '", fields[column[kTrack]], "'"}));
      continue;
    }
    TrackState s;
    double ts = 0;
    std::array<double, 7> v{};  // x y vx vy psi length width
    const std::array<Column, 7> numeric{kX, kY, kVx, kVy, kPsi, kLength, kWidth};
    if (!parse_number(fields[column[kFrame]], s.frame)) {
      fail("frame_id", cat({"not an integer: '", fields[column[kFrame]], "'"}));
      continue;
    }
    // The frame index holds one entry per frame of the recording's span: an unbounded frame
    // id (a corrupt row) would allocate without bound.
    if (s.frame < 0 || s.frame > kMaxFrame) {
      fail("frame_id", cat({"must be in [0, ", std::to_string(kMaxFrame), "], got '",
                            fields[column[kFrame]], "'"}));
      continue;
    }
    if (!parse_number(fields[column[kTimestamp]], ts) || !std::isfinite(ts)) {
      fail("timestamp_ms", cat({"not a finite number: '", fields[column[kTimestamp]], "'"}));
      continue;
    }
    bool ok = true;
    for (std::size_t i = 0; i < numeric.size() && ok; ++i) {
      const std::string_view f = fields[column[numeric[i]]];
      if (!parse_number(f, v[i])) {
        fail(std::string(kNames[numeric[i]]), cat({"not a number: '", f, "'"}));
        ok = false;
      } else if (!std::isfinite(v[i])) {
        fail(std::string(kNames[numeric[i]]), cat({"must be finite, got '", f, "'"}));
        ok = false;
      } else if ((numeric[i] == kLength || numeric[i] == kWidth) &&
                 !(v[i] > 0 && v[i] <= kMaxBoxSize)) {
        fail(std::string(kNames[numeric[i]]),
             cat({"must be > 0 and <= 1e6 (metres), got '", f, "'"}));
        ok = false;
      } else if ((numeric[i] == kX || numeric[i] == kY) && !(std::abs(v[i]) <= kMaxCoordinate)) {
        fail(std::string(kNames[numeric[i]]), cat({"must be within ±1e9 (metres), got '", f, "'"}));
        ok = false;
      } else if ((numeric[i] == kVx || numeric[i] == kVy) && !(std::abs(v[i]) <= kMaxSpeed)) {
        fail(std::string(kNames[numeric[i]]),
             cat({"must be within ±1000 (metres per second), got '", f, "'"}));
        ok = false;
      }
    }
    if (!ok) continue;
    s.time = ts / 1000.0;
    s.pose = {v[0], v[1], v[4]};
    s.vx = v[2];
    s.vy = v[3];
    Track& t = track->track;
    if (!t.states.empty() && !(s.time > t.states.back().time && s.frame > t.states.back().frame)) {
      fail("timestamp_ms",
           cat({"time does not increase within track ", std::to_string(track_id),
                " (previous row at ", std::to_string(std::llround(t.states.back().time * 1000.0)),
                " ms)"}));
      continue;
    }
    // Everything downstream counts time in frames of 0.1 s; a recording at another rate would
    // load and silently run every model at the wrong speed.
    if (!t.states.empty()) {
      const TrackState& first = t.states.front();
      const double expected =
          first.time * 1000.0 + static_cast<double>(s.frame - first.frame) * kFrameMs;
      if (!(std::abs(ts - expected) <= kTimestampToleranceMs)) {
        fail("timestamp_ms",
             cat({"must be 100 ms per frame_id from the track's first row (10 Hz): expected ",
                  std::to_string(std::llround(expected)), ", got '", fields[column[kTimestamp]],
                  "'"}));
        continue;
      }
    }
    if (t.states.empty()) {
      t.id = track_id;
      t.agent_type = std::string(fields[column[kType]]);
      t.box = {v[5], v[6]};
    }
    t.states.push_back(s);
    ++track->rows;
  }

  rec.skipped_rows = orphan_rows;
  for (auto& [id, p] : pending) {
    if (p.bad) {
      ++rec.skipped_tracks;
      rec.skipped_rows += p.rows;
      continue;
    }
    rec.rows += p.rows;
    rec.tracks.push_back(std::move(p.track));
  }
  if (rec.tracks.empty()) {
    rec.first_frame = 0;
    rec.last_frame = -1;
    return rec;
  }
  rec.first_frame = rec.tracks.front().states.front().frame;
  rec.last_frame = rec.tracks.front().states.back().frame;
  for (const Track& t : rec.tracks) {
    rec.first_frame = std::min(rec.first_frame, t.states.front().frame);
    rec.last_frame = std::max(rec.last_frame, t.states.back().frame);
  }
  rec.frames.resize(static_cast<std::size_t>(rec.last_frame - rec.first_frame + 1));
  for (std::size_t i = 0; i < rec.tracks.size(); ++i) {
    for (const TrackState& s : rec.tracks[i].states) {
      rec.frames[static_cast<std::size_t>(s.frame - rec.first_frame)].push_back(
          static_cast<std::uint32_t>(i));
    }
  }
  return rec;
}

std::vector<std::filesystem::path> find_track_files(const std::filesystem::path& given) {
  // A file's site is its parent directory's name, so `--data .` must list /abs/SITE/FILE, not
  // ./FILE (site "."): absolute and without "." or "..". Symbolic links are kept as they are,
  // except that a ".." is resolved where it is on disk: after a link, LINK/.. is the link
  // target's parent, not the directory the link is in.
  const bool up = std::find(given.begin(), given.end(), "..") != given.end();
  auto data_dir = up ? std::filesystem::weakly_canonical(std::filesystem::absolute(given))
                     : std::filesystem::absolute(given).lexically_normal();
  if (!data_dir.has_filename() && data_dir.has_relative_path()) data_dir = data_dir.parent_path();
  std::error_code ec;
  if (!std::filesystem::is_directory(data_dir, ec)) {
    throw TrackFileError(given.string(), 0, "", "not a directory");
  }
  std::vector<std::filesystem::path> out;
  for (auto it = std::filesystem::recursive_directory_iterator(data_dir, ec);
       !ec && it != std::filesystem::recursive_directory_iterator(); it.increment(ec)) {
    if (!it->is_regular_file()) continue;
    const std::string n = it->path().filename().string();
    auto ends_with = [&](std::string_view suffix) {
      return n.size() >= suffix.size() &&
             n.compare(n.size() - suffix.size(), suffix.size(), suffix) == 0;
    };
    if (ends_with(".csv") || ends_with(".csv.gz")) out.push_back(it->path());
  }
  if (ec) throw TrackFileError(given.string(), 0, "", cat({"cannot list: ", ec.message()}));
  std::sort(out.begin(), out.end());
  if (out.empty()) {
    throw TrackFileError(given.string(), 0, "", "holds no .csv or .csv.gz file");
  }
  // A recording's session ids are "SITE/FILE#k" (Recording::id()), the site being the parent
  // directory's name: two files with the same SITE/FILE in different subtrees (two copies of a
  // site, a world inside a world) would be merged into one exchangeability unit, silently.
  std::map<std::string, const std::filesystem::path*> seen;
  for (const auto& file : out) {
    const std::string id =
        cat({file.parent_path().filename().string(), "/", file.filename().string()});
    const auto [it, fresh] = seen.emplace(id, &file);
    if (!fresh) {
      throw TrackFileError(given.string(), 0, "",
                           cat({"holds two track files named ", id, ", ", it->second->string(),
                                " and ", file.string(),
                                ": their sessions would have the same ids and be counted as one; "
                                "give --data a directory that holds one copy of each site"}));
    }
  }
  return out;
}

}  // namespace clearcert::replay
