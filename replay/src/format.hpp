// Number formatting shared by the replay's writers (internal).
#pragma once

#include <charconv>
#include <cmath>
#include <sstream>
#include <string>

#include "clearcert/conformal.hpp"

namespace clearcert::replay::format {

// Shortest round-trip decimal: the same double always prints the same text.
inline std::string shortest(double v) {
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  char buf[64];
  auto [ptr, ec] = std::to_chars(buf, buf + sizeof buf, v);
  return ec == std::errc() ? std::string(buf, ptr) : std::string("nan");
}

// Fixed decimals for tables; values that round to zero print as 0 (no "-0.00").
inline std::string fixed(double v, int digits) {
  if (std::isinf(v)) return v > 0 ? "+∞" : "−∞";
  if (std::abs(v) < 0.5 * std::pow(10.0, -digits)) v = 0.0;
  std::ostringstream o;
  o.setf(std::ios::fixed);
  o.precision(digits);
  o << v;
  return o.str();
}

// "value [lower, upper]" with three decimals.
inline std::string proportion(const Proportion& p) {
  return fixed(p.value, 3) + " [" + fixed(p.lower, 3) + ", " + fixed(p.upper, 3) + "]";
}

}  // namespace clearcert::replay::format
