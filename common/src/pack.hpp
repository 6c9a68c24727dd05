// Packs of doubles (and floats) for the batched margin kernel (private to the core).
//
// GCC/Clang vector extensions: the arithmetic reads like scalar code, and the compiler emits
// it for the enclosing function's target, one register per pack. The kernel is instantiated
// once per instruction set with that set's register width
// and the best one is picked at run time (trajectory.cpp), so no -march flag is needed.
//
// Helpers take and return packs through references only: a pack passed by value would have a
// different calling convention per instruction set.
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <limits>

namespace clearcert::detail {

// A pack of W doubles and its same-sized integer pack (for sign and quadrant bits). W is the
// register width of the instruction set: 8 for AVX-512, 4 for AVX2, 2 for SSE2. Single
// precision packs (2W floats per register) serve the kernel's pruning pass.
template <class T, std::size_t W>
struct PackTypes;
#define CLEARCERT_PACK_TYPES(T, W, I)                                          \
  template <>                                                                  \
  struct PackTypes<T, W> {                                                     \
    typedef T Pack __attribute__((vector_size(W * sizeof(T))));                \
    typedef I Bits __attribute__((vector_size(W * sizeof(T))));                \
    static constexpr I kMagnitude = std::numeric_limits<I>::max(); /* ~sign */ \
  };
CLEARCERT_PACK_TYPES(double, 8, std::int64_t)
CLEARCERT_PACK_TYPES(double, 4, std::int64_t)
CLEARCERT_PACK_TYPES(double, 2, std::int64_t)
CLEARCERT_PACK_TYPES(float, 16, std::int32_t)
CLEARCERT_PACK_TYPES(float, 8, std::int32_t)
CLEARCERT_PACK_TYPES(float, 4, std::int32_t)
CLEARCERT_PACK_TYPES(float, 2, std::int32_t)
#undef CLEARCERT_PACK_TYPES

template <class T, std::size_t W>
using PackOf = typename PackTypes<T, W>::Pack;
template <std::size_t W>
using Pack = PackOf<double, W>;
template <std::size_t W>
using PackBits = typename PackTypes<double, W>::Bits;

// Data rows are padded to this many lanes, a multiple of every pack width (float or double).
constexpr std::size_t kRowAlign = 16;

template <class V, class T>
inline void load(V& out, const T* p) {
  std::memcpy(&out, p, sizeof out);
}
template <class V, class T>
inline void store(T* p, const V& v) {
  std::memcpy(p, &v, sizeof v);
}
template <class T, std::size_t W>
inline void abs_of(PackOf<T, W>& v) {  // clears the sign bits: one instruction
  using Types = PackTypes<T, W>;
  v = reinterpret_cast<PackOf<T, W>>(reinterpret_cast<typename Types::Bits>(v) & Types::kMagnitude);
}
template <std::size_t W>
inline void abs_of(Pack<W>& v) {
  abs_of<double, W>(v);
}

// Angles up to this magnitude take the packed sin/cos below (2·|x|/π < 2^17 keeps the
// Cody–Waite reduction exact); larger ones fall back to std::sin/std::cos.
constexpr double kPackTrigLimit = 1e5;

// sin x and cos x for |x| ≤ kPackTrigLimit to within about one ulp: x = n·π/2 + r with
// |r| ≤ π/4, the fdlibm/FreeBSD kernels for sin r and cos r, then the quadrant n mod 4.
template <std::size_t W>
inline void sincos_pack(const Pack<W>& x, Pack<W>& sin_x, Pack<W>& cos_x) {
  using V = Pack<W>;
  constexpr double kTwoOverPi = 6.36619772367581382433e-01;
  constexpr double kPiOver2Hi = 1.57079632673412561417e+00;  // first 33 bits of π/2
  constexpr double kPiOver2Lo = 6.07710050650619224932e-11;  // π/2 − kPiOver2Hi
  constexpr double kRoundShift = 0x1.8p52;                   // adding it rounds to an integer
  const V shifted = x * kTwoOverPi + kRoundShift;
  const V n = shifted - kRoundShift;
  // The low mantissa bits of `shifted` hold n in two's complement, so they give n mod 4.
  PackBits<W> quadrant;
  std::memcpy(&quadrant, &shifted, sizeof quadrant);
  quadrant &= 3;
  const V r = (x - n * kPiOver2Hi) - n * kPiOver2Lo;

  const V z = r * r;
  const V w = z * z;
  const V sin_poly = 8.33333333332248946124e-03 +
                     z * (-1.98412698298579493134e-04 + z * 2.75573137070700676789e-06) +
                     z * w * (-2.50507602534068634195e-08 + z * 1.58969099521155010221e-10);
  const V sin_r = r + z * r * (-1.66666666666666324348e-01 + z * sin_poly);
  const V cos_poly = z * (4.16666666666666019037e-02 +
                          z * (-1.38888888888741095749e-03 + z * 2.48015872894767294178e-05)) +
                     w * w *
                         (-2.75573143513906633035e-07 +
                          z * (2.08757232129817482790e-09 + z * -1.13596475577881948265e-11));
  const V half_z = 0.5 * z;
  const V one_minus = 1.0 - half_z;
  const V cos_r = one_minus + (((1.0 - one_minus) - half_z) + z * cos_poly);

  // Quadrant n: (sin, cos) = (s, c), (c, −s), (−s, −c), (−c, s).
  const PackBits<W> odd = (quadrant & 1) != 0;
  sin_x = odd ? cos_r : sin_r;
  cos_x = odd ? sin_r : cos_r;
  sin_x = (quadrant & 2) != 0 ? -sin_x : sin_x;
  cos_x = ((quadrant + 1) & 2) != 0 ? -cos_x : cos_x;
}

}  // namespace clearcert::detail
