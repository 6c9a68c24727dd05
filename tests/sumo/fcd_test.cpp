// SUMO's frame to ours, and the streaming FCD parser.
#include "clearcert/sumo/fcd.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <string>
#include <vector>

#include "clearcert/error.hpp"

namespace clearcert::sumo {
namespace {

constexpr double kPi = std::numbers::pi;

TEST(SumoFrame, AngleClockwiseFromNorthBecomesHeadingCounterClockwiseFromX) {
  EXPECT_NEAR(heading_from_sumo_angle(0), kPi / 2, 1e-15);     // north
  EXPECT_NEAR(heading_from_sumo_angle(90), 0, 1e-15);          // east
  EXPECT_NEAR(heading_from_sumo_angle(180), -kPi / 2, 1e-15);  // south
  EXPECT_NEAR(heading_from_sumo_angle(270), kPi, 1e-15);       // west: π, not −π
  EXPECT_NEAR(heading_from_sumo_angle(45), kPi / 4, 1e-15);
  EXPECT_NEAR(heading_from_sumo_angle(359), kPi / 2 + kPi / 180, 1e-12);
  EXPECT_NEAR(heading_from_sumo_angle(-90), kPi, 1e-12);
}

TEST(SumoFrame, BoxCentreIsHalfALengthBehindTheFrontBumper) {
  // Driving east: the centre is 2.25 m west of the bumper.
  Pose p = box_centre_pose(10.0, 5.0, 90.0, 4.5);
  EXPECT_NEAR(p.x, 7.75, 1e-12);
  EXPECT_NEAR(p.y, 5.0, 1e-12);
  EXPECT_NEAR(p.yaw, 0.0, 1e-15);
  // Driving north-west (315°): behind is south-east.
  p = box_centre_pose(0.0, 0.0, 315.0, 2.0 * std::sqrt(2.0));
  EXPECT_NEAR(p.x, 1.0, 1e-12);
  EXPECT_NEAR(p.y, -1.0, 1e-12);
  EXPECT_NEAR(p.yaw, 3 * kPi / 4, 1e-12);
}

const std::string kFcd = R"(<?xml version="1.0" encoding="UTF-8"?>
<fcd-export xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance">
    <timestep time="60.10">
        <vehicle id="veh0" x="12.50" y="-3.25" angle="90.00" type="car" speed="13.89"/>
        <vehicle id="veh1" x="1.00" y="2.00" angle="180.00" type="truck" speed="0.00"/>
    </timestep>
    <timestep time="60.20"/>
    <timestep time="60.30">
        <vehicle id="veh1" x="1.00" y="1.90" angle="180.00" type="truck" speed="1.00"/>
    </timestep>
</fcd-export>
)";

TEST(FcdParser, ReadsEveryVehicleOfEveryTimestepWhateverTheChunks) {
  for (std::size_t chunk : {std::size_t{1}, std::size_t{7}, kFcd.size()}) {
    std::vector<std::string> seen;
    FcdParser parser([&](const FcdSample& s) {
      seen.push_back(std::string(s.id) + "@" + std::to_string(std::lround(s.time * 10)) + ":" +
                     std::string(s.type));
      if (s.id == "veh0") {
        EXPECT_DOUBLE_EQ(s.x, 12.5);
        EXPECT_DOUBLE_EQ(s.y, -3.25);
        EXPECT_DOUBLE_EQ(s.angle_degrees, 90.0);
        EXPECT_DOUBLE_EQ(s.speed, 13.89);
      }
    });
    for (std::size_t i = 0; i < kFcd.size(); i += chunk) {
      parser.feed(std::string_view(kFcd).substr(i, chunk));
    }
    parser.feed({}, true);
    EXPECT_EQ(parser.samples(), 3u);
    EXPECT_EQ(seen, (std::vector<std::string>{"veh0@601:car", "veh1@601:truck", "veh1@603:truck"}))
        << "chunk " << chunk;
  }
}

TEST(FcdParser, AVehicleWithoutPositionOrABrokenDocumentIsAnError) {
  FcdParser missing([](const FcdSample&) {});
  try {
    missing.feed(
        R"(<fcd-export><timestep time="0"><vehicle id="a" x="1" angle="0" speed="0" type="car"/>)");
    FAIL();
  } catch (const InvalidArgument& e) {
    EXPECT_EQ(e.field(), "fcd line 1.vehicle");
  }
  FcdParser nan([](const FcdSample&) {});
  try {
    nan.feed(
        R"(<fcd-export><timestep time="0"><vehicle id="a" x="nan" y="0" angle="0" speed="0" type="car"/>)");
    FAIL();
  } catch (const InvalidArgument& e) {
    EXPECT_EQ(e.field(), "fcd line 1.x");
  }
  FcdParser cut([](const FcdSample&) {});
  EXPECT_THROW(cut.feed("<fcd-export><timestep time=\"0\">", /*last=*/true), std::runtime_error);
}

}  // namespace
}  // namespace clearcert::sumo
