// Accumulates the states of one simulated recording and writes it as an INTERACTION track file
// (`track_id,frame_id,timestamp_ms,agent_type,x,y,vx,vy,psi_rad,length,width`, gzip, rows by
// track then frame, numbers in fixed millimetre/milliradian precision), the format the replay
// reads. Track ids are assigned 1, 2, ... in order of first appearance of the vehicles kept, so
// the same simulation gives the same bytes.
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <map>
#include <set>
#include <string>
#include <vector>

#include "clearcert/geometry.hpp"

namespace clearcert::sumo {

class RecordingWriter {
 public:
  // `frame` counts from 1 at the first recorded step; one frame is `frame_seconds`.
  explicit RecordingWriter(double frame_seconds = 0.1) : frame_seconds_(frame_seconds) {}

  void add(const std::string& vehicle, const std::string& type, const Box& box, std::int64_t frame,
           const Pose& pose, double speed);

  // Writes every vehicle not in `removed`; returns the number of rows written.
  std::size_t write(const std::filesystem::path& file, const std::set<std::string>& removed) const;

  std::size_t vehicles() const { return order_.size(); }
  bool has(const std::string& vehicle) const { return vehicles_.count(vehicle) > 0; }

 private:
  struct State {
    std::int64_t frame;
    Pose pose;
    double speed;
  };
  struct Vehicle {
    std::string type;
    Box box;
    std::vector<State> states;
  };
  double frame_seconds_;
  std::vector<std::string> order_;  // first appearance
  std::map<std::string, Vehicle> vehicles_;
};

}  // namespace clearcert::sumo
