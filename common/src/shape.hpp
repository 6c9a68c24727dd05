// Element counts of multi-dimensional inputs, without wrap-around (private to the core).
//
// A shape check compares a span's length with the product of the stated dimensions. In
// std::size_t arithmetic that product wraps modulo 2^64, so count = 2^63, steps = 2 "needs" 0
// poses and an empty span passed the check. These products report the overflow instead, and a
// shape whose element count is not a std::size_t describes no array a span could hold.
#pragma once

#include <algorithm>
#include <cstddef>
#include <initializer_list>
#include <optional>

namespace clearcert::detail {

// a · b · …, or nullopt when the product does not fit a std::size_t. A zero factor makes it 0
// whatever the others are, as it is for the array.
inline std::optional<std::size_t> product(std::initializer_list<std::size_t> factors) {
  if (std::find(factors.begin(), factors.end(), std::size_t{0}) != factors.end()) return 0;
  std::size_t p = 1;
  for (const std::size_t f : factors) {
    if (__builtin_mul_overflow(p, f, &p)) return std::nullopt;
  }
  return p;
}

// Whether `size` elements are exactly a · b · … of them; never when the product overflows.
inline bool is_product(std::size_t size, std::initializer_list<std::size_t> factors) {
  const std::optional<std::size_t> p = product(factors);
  return p && *p == size;
}

}  // namespace clearcert::detail
