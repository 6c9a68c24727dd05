// Exact products with a number as it is written in decimal (private to the core).
//
// Settings such as η = 0.1 or β = 0.3 are decimals, but their doubles are not: 0.3 × 10
// is 3.0000000000000004 in floating point. Reading the double back through its shortest
// round-trip decimal form (0.3 = 3/10) and multiplying in integers gives the count that the
// written setting means, with no tolerance to tune.
#pragma once

#include <charconv>
#include <cstdint>
#include <stdexcept>
#include <system_error>

namespace clearcert::detail {

// count · v = whole + fraction, for v ∈ (0, 1] read as its shortest decimal; fraction ∈ [0, 1).
struct ScaledDecimal {
  unsigned __int128 whole;
  double fraction;
};
inline ScaledDecimal scale_by_decimal(unsigned __int128 count, double v) {
  // Shortest round-trip form in scientific notation: "d.ddde-XX", at most 17 digits.
  char buf[40];
  const auto [end, ec] = std::to_chars(buf, buf + sizeof buf, v, std::chars_format::scientific);
  if (ec != std::errc() || !(v > 0 && v <= 1)) {
    throw std::logic_error("scale_by_decimal: v must be in (0, 1]");  // callers validate first
  }
  std::uint64_t mantissa = 0;
  int digits = 0;
  const char* p = buf;
  for (; p != end && *p != 'e'; ++p) {
    if (*p == '.') continue;
    mantissa = mantissa * 10 + static_cast<std::uint64_t>(*p - '0');
    ++digits;
  }
  int exponent = 0;
  std::from_chars(p + 1, end, exponent);  // p points at 'e'
  // v = mantissa / 10^denominator_digits; v ≤ 1 makes the count ≥ 0.
  const int denominator_digits = digits - 1 - exponent;
  const unsigned __int128 product = count * mantissa;  // < 2^64 · 10^17 < 2^121
  if (denominator_digits > 38) {  // 10^D no longer fits: count · v < 2^121 / 10^39 < 1
    return {0, static_cast<double>(count) * v};
  }
  unsigned __int128 denominator = 1;
  for (int i = 0; i < denominator_digits; ++i) denominator *= 10;
  return {product / denominator,
          static_cast<double>(product % denominator) / static_cast<double>(denominator)};
}

}  // namespace clearcert::detail
