// SUMO floating-car data (FCD) to logged agent states.
//
// SUMO reports a vehicle by its front-bumper centre and an angle in degrees clockwise from
// north; a recording holds the box centre and a heading in radians counter-clockwise from +x.
// FcdParser reads `sumo --fcd-output` as a stream (10 minutes of a small site are hundreds of
// megabytes of XML), feeding each <vehicle> of each <timestep> to a callback.
#pragma once

#include <cstddef>
#include <functional>
#include <memory>
#include <string_view>

#include "clearcert/geometry.hpp"

namespace clearcert::sumo {

// One <vehicle> element of one <timestep>.
struct FcdSample {
  double time = 0;           // s, the timestep's time
  std::string_view id;       // valid during the callback only
  std::string_view type;     // the vType id SUMO drew for the vehicle
  double x = 0, y = 0;       // front-bumper centre, m
  double angle_degrees = 0;  // clockwise from north
  double speed = 0;          // m/s along the heading
};

// Heading in (−π, π], counter-clockwise from +x, of a SUMO angle (clockwise from north).
double heading_from_sumo_angle(double angle_degrees);

// The box-centre pose of a vehicle of `length` whose front-bumper centre is (x, y).
Pose box_centre_pose(double front_x, double front_y, double angle_degrees, double length);

class FcdParser {
 public:
  using Callback = std::function<void(const FcdSample&)>;
  explicit FcdParser(Callback on_sample);
  ~FcdParser();
  FcdParser(const FcdParser&) = delete;
  FcdParser& operator=(const FcdParser&) = delete;

  // Feeds the next chunk; `last` marks the end of the document. Throws std::runtime_error
  // with the XML error and its line, or InvalidArgument for a vehicle missing an attribute.
  void feed(std::string_view chunk, bool last = false);
  std::size_t samples() const;

 private:
  struct State;
  std::unique_ptr<State> state_;
};

}  // namespace clearcert::sumo
