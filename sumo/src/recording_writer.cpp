#include "clearcert/sumo/recording_writer.hpp"

#include <zlib.h>

#include <charconv>
#include <cmath>
#include <stdexcept>

namespace clearcert::sumo {
namespace {

// Fixed-point decimal, as the dataset's own files write them (0.001 m, 0.001 rad).
void append_fixed(std::string& out, double value, int digits) {
  char buffer[64];
  if (value == 0) value = 0;  // no "-0.000"
  auto [end, ec] =
      std::to_chars(buffer, buffer + sizeof buffer, value, std::chars_format::fixed, digits);
  if (ec != std::errc()) throw std::runtime_error("recording: cannot format a number");
  std::string_view text(buffer, static_cast<std::size_t>(end - buffer));
  if (text.find_first_not_of("-0.") == std::string_view::npos && text.front() == '-') {
    text.remove_prefix(1);  // -0.0004 rounds to "-0.000"
  }
  out.append(text);
}

}  // namespace

void RecordingWriter::add(const std::string& vehicle, const std::string& type, const Box& box,
                          std::int64_t frame, const Pose& pose, double speed) {
  auto [it, inserted] = vehicles_.try_emplace(vehicle);
  if (inserted) {
    order_.push_back(vehicle);
    it->second.type = type;
    it->second.box = box;
  }
  it->second.states.push_back({frame, pose, speed});
}

std::size_t RecordingWriter::write(const std::filesystem::path& file,
                                   const std::set<std::string>& removed) const {
  gzFile gz = gzopen(file.c_str(), "wb6");
  if (!gz) throw std::runtime_error(file.string() + ": cannot write");
  std::string text = "track_id,frame_id,timestamp_ms,agent_type,x,y,vx,vy,psi_rad,length,width\n";
  std::size_t rows = 0;
  std::int64_t track_id = 0;
  bool ok = true;
  for (const auto& name : order_) {
    if (removed.count(name)) continue;
    ++track_id;
    const Vehicle& v = vehicles_.at(name);
    for (const State& s : v.states) {
      const auto ms = static_cast<std::int64_t>(std::llround(s.frame * frame_seconds_ * 1000));
      text += std::to_string(track_id);
      text += ',';
      text += std::to_string(s.frame);
      text += ',';
      text += std::to_string(ms);
      text += ',';
      text += v.type;
      for (double value : {s.pose.x, s.pose.y, s.speed * std::cos(s.pose.yaw),
                           s.speed * std::sin(s.pose.yaw), s.pose.yaw, v.box.length, v.box.width}) {
        text += ',';
        append_fixed(text, value, 3);
      }
      text += '\n';
      ++rows;
      if (text.size() > (1 << 20)) {
        ok = ok && gzwrite(gz, text.data(), static_cast<unsigned>(text.size())) > 0;
        text.clear();
      }
    }
  }
  if (!text.empty()) ok = ok && gzwrite(gz, text.data(), static_cast<unsigned>(text.size())) > 0;
  if (gzclose(gz) != Z_OK || !ok) throw std::runtime_error(file.string() + ": write failed");
  return rows;
}

}  // namespace clearcert::sumo
