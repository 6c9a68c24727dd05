// A simulated recording is a track file the replay's own loader reads back exactly.
#include "clearcert/sumo/recording_writer.hpp"

#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

#include "clearcert/replay/tracks.hpp"
#include "temp_dir.hpp"

namespace clearcert::sumo {
namespace {

using testing::TempDir;

std::string bytes(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream o;
  o << in.rdbuf();
  return o.str();
}

RecordingWriter three_vehicles() {
  RecordingWriter w;
  // Interleaved as SUMO reports them: per timestep, every vehicle.
  for (std::int64_t f = 1; f <= 3; ++f) {
    w.add("flow.7", "car", {4.5, 1.8}, f, {10.0 + f, -2.0, 0.5}, 2.0);
    if (f >= 2) w.add("ramp.0", "truck", {11.0, 2.5}, f, {-1.0, 4.0 - 0.1 * f, -1.5707963}, 0);
    w.add("jammed", "van", {5.5, 2.0}, f, {0, 0, 0}, 0);
  }
  return w;
}

TEST(RecordingWriter, TheLoaderReadsBackEveryKeptStateInTrackOrder) {
  TempDir dir;
  const auto file = dir.path / "SITE" / "vehicle_tracks_000.csv.gz";
  std::filesystem::create_directories(file.parent_path());
  const RecordingWriter w = three_vehicles();
  EXPECT_EQ(w.write(file, {"jammed"}), 5u);

  const replay::Recording rec = replay::load_recording(file);
  EXPECT_EQ(rec.site, "SITE");
  ASSERT_EQ(rec.tracks.size(), 2u);  // the removed vehicle is gone, ids stay consecutive
  const replay::Track& car = rec.tracks[0];
  EXPECT_EQ(car.id, 1);
  EXPECT_EQ(car.agent_type, "car");
  EXPECT_DOUBLE_EQ(car.box.length, 4.5);
  ASSERT_EQ(car.states.size(), 3u);
  EXPECT_EQ(car.states[1].frame, 2);
  EXPECT_DOUBLE_EQ(car.states[1].time, 0.2);
  EXPECT_DOUBLE_EQ(car.states[1].pose.x, 12.0);
  EXPECT_DOUBLE_EQ(car.states[1].pose.yaw, 0.5);
  EXPECT_NEAR(car.states[1].vx, 2.0 * std::cos(0.5), 5e-4);  // millimetre precision on file
  EXPECT_NEAR(car.states[1].vy, 2.0 * std::sin(0.5), 5e-4);
  const replay::Track& truck = rec.tracks[1];
  EXPECT_EQ(truck.id, 2);
  EXPECT_EQ(truck.states.front().frame, 2);
  EXPECT_DOUBLE_EQ(truck.states.front().pose.y, 3.8);
  EXPECT_DOUBLE_EQ(truck.states.front().pose.yaw, -1.571);
  EXPECT_DOUBLE_EQ(truck.box.width, 2.5);
  EXPECT_EQ(rec.first_frame, 1);
  EXPECT_EQ(rec.last_frame, 3);
}

TEST(RecordingWriter, SameStatesGiveTheSameBytes) {
  TempDir dir;
  three_vehicles().write(dir.path / "a.csv.gz", {});
  three_vehicles().write(dir.path / "b.csv.gz", {});
  EXPECT_EQ(bytes(dir.path / "a.csv.gz"), bytes(dir.path / "b.csv.gz"));
  three_vehicles().write(dir.path / "c.csv.gz", {"flow.7"});
  EXPECT_NE(bytes(dir.path / "a.csv.gz"), bytes(dir.path / "c.csv.gz"));
}

}  // namespace
}  // namespace clearcert::sumo
