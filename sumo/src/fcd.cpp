#include "clearcert/sumo/fcd.hpp"

#include <expat.h>

#include <Eigen/Core>
#include <charconv>
#include <cmath>
#include <cstring>
#include <numbers>
#include <stdexcept>
#include <string>

#include "clearcert/error.hpp"

namespace clearcert::sumo {

double heading_from_sumo_angle(double angle_degrees) {
  double psi = (90.0 - angle_degrees) * std::numbers::pi / 180.0;
  psi = std::remainder(psi, 2.0 * std::numbers::pi);  // [−π, π]
  return psi <= -std::numbers::pi ? psi + 2.0 * std::numbers::pi : psi;
}

Pose box_centre_pose(double front_x, double front_y, double angle_degrees, double length) {
  const double psi = heading_from_sumo_angle(angle_degrees);
  const Eigen::Vector2d heading(std::cos(psi), std::sin(psi));
  const Eigen::Vector2d centre = Eigen::Vector2d(front_x, front_y) - 0.5 * length * heading;
  return {centre.x(), centre.y(), psi};
}

struct FcdParser::State {
  XML_Parser parser = nullptr;
  Callback on_sample;
  double time = 0;
  std::size_t samples = 0;
  std::exception_ptr error;  // thrown from a callback: rethrown once expat has stopped

  static void on_start(void* user, const XML_Char* name, const XML_Char** attributes);
};

namespace {

double number(const char* text, const char* field, std::size_t line) {
  double v = 0;
  const char* end = text + std::strlen(text);
  const auto [ptr, ec] = std::from_chars(text, end, v);
  if (ec != std::errc() || ptr != end || !std::isfinite(v)) {
    throw InvalidArgument("fcd line " + std::to_string(line) + "." + field,
                          "must be a finite number, got '" + std::string(text) + "'");
  }
  return v;
}

}  // namespace

void FcdParser::State::on_start(void* user, const XML_Char* name, const XML_Char** attributes) {
  auto& s = *static_cast<FcdParser::State*>(user);
  if (s.error) return;
  try {
    const auto line = static_cast<std::size_t>(XML_GetCurrentLineNumber(s.parser));
    if (std::strcmp(name, "timestep") == 0) {
      for (auto a = attributes; *a; a += 2) {
        if (std::strcmp(a[0], "time") == 0) s.time = number(a[1], "time", line);
      }
      return;
    }
    if (std::strcmp(name, "vehicle") != 0) return;
    FcdSample sample;
    sample.time = s.time;
    int seen = 0;
    for (auto a = attributes; *a; a += 2) {
      const char* key = a[0];
      const char* value = a[1];
      if (std::strcmp(key, "id") == 0)
        sample.id = value, seen |= 1;
      else if (std::strcmp(key, "x") == 0)
        sample.x = number(value, "x", line), seen |= 2;
      else if (std::strcmp(key, "y") == 0)
        sample.y = number(value, "y", line), seen |= 4;
      else if (std::strcmp(key, "angle") == 0)
        sample.angle_degrees = number(value, "angle", line), seen |= 8;
      else if (std::strcmp(key, "speed") == 0)
        sample.speed = number(value, "speed", line), seen |= 16;
      else if (std::strcmp(key, "type") == 0)
        sample.type = value, seen |= 32;
    }
    if (seen != 63) {
      throw InvalidArgument("fcd line " + std::to_string(line) + ".vehicle",
                            "needs the attributes id, x, y, angle, speed and type");
    }
    ++s.samples;
    s.on_sample(sample);
  } catch (...) {
    s.error = std::current_exception();
    XML_StopParser(s.parser, XML_FALSE);
  }
}

FcdParser::FcdParser(Callback on_sample) : state_(std::make_unique<State>()) {
  state_->on_sample = std::move(on_sample);
  state_->parser = XML_ParserCreate(nullptr);
  if (!state_->parser) throw std::bad_alloc();
  XML_SetUserData(state_->parser, state_.get());
  XML_SetStartElementHandler(state_->parser, State::on_start);
}

FcdParser::~FcdParser() { XML_ParserFree(state_->parser); }

void FcdParser::feed(std::string_view chunk, bool last) {
  const auto status = XML_Parse(state_->parser, chunk.data(), static_cast<int>(chunk.size()),
                                last ? XML_TRUE : XML_FALSE);
  if (state_->error) std::rethrow_exception(state_->error);
  if (status != XML_STATUS_OK) {
    throw std::runtime_error("fcd line " +
                             std::to_string(XML_GetCurrentLineNumber(state_->parser)) + ": " +
                             XML_ErrorString(XML_GetErrorCode(state_->parser)));
  }
}

std::size_t FcdParser::samples() const { return state_->samples; }

}  // namespace clearcert::sumo
