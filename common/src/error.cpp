#include "clearcert/error.hpp"

#include <cmath>

namespace clearcert {

InvalidArgument::InvalidArgument(std::string field, std::string reason)
    : std::invalid_argument(field + ": " + reason),
      field_(std::move(field)),
      reason_(std::move(reason)) {}

void require_finite(double value, std::string_view field) {
  require(std::isfinite(value), field, "must be finite");
}

}  // namespace clearcert
