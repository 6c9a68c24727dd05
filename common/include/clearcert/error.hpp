// The project's one error model (docs/error-model.md).
//
// Invalid input is reported by throwing InvalidArgument, which names the offending field
// and the reason. Functions validate at their entry, before any work or any write, so a
// throw never leaves partial results behind. Services catch it at their boundary and map it
// to their wire status (gRPC INVALID_ARGUMENT, Certificate status INVALID_QUERY); nothing
// else is expected to be thrown by the core except std::bad_alloc.
#pragma once

#include <stdexcept>
#include <string>
#include <string_view>

namespace clearcert {

class InvalidArgument : public std::invalid_argument {
 public:
  InvalidArgument(std::string field, std::string reason);

  // Dotted path of the offending input, e.g. "candidates[3].poses[7].yaw".
  const std::string& field() const noexcept { return field_; }
  const std::string& reason() const noexcept { return reason_; }

 private:
  std::string field_;
  std::string reason_;
};

// Throws InvalidArgument(field, reason) unless `condition` holds.
inline void require(bool condition, std::string_view field, std::string_view reason) {
  if (!condition) throw InvalidArgument(std::string(field), std::string(reason));
}

// Throws unless `value` is finite ("must be finite").
void require_finite(double value, std::string_view field);

}  // namespace clearcert
