// peendem/core/lanes.hpp: a three-component vector over any number type S (float, double or an
// xsimd batch), so one force formula serves the scalar and the SIMD path.
#pragma once

#include <cmath>
#include <cstddef>
#include <type_traits>

// GCC 12 flags its own AVX-512 intrinsics (_mm512_sqrt_pd, _mm512_max_pd: an intentionally
// undefined pass-through operand) as uninitialised when they are inlined through a law's formula
// into a batch loop; the warning is spurious. The headers that write formulas over batches wrap
// themselves in these (a user's code that inlines them then gets no warning either).
#if defined(__GNUC__) && !defined(__clang__)
#define PEENDEM_INTRINSIC_WARNINGS_OFF                               \
  _Pragma("GCC diagnostic push") _Pragma("GCC diagnostic ignored \"-Wuninitialized\"") \
      _Pragma("GCC diagnostic ignored \"-Wmaybe-uninitialized\"")
#define PEENDEM_INTRINSIC_WARNINGS_ON _Pragma("GCC diagnostic pop")
#else
#define PEENDEM_INTRINSIC_WARNINGS_OFF
#define PEENDEM_INTRINSIC_WARNINGS_ON
#endif

namespace peendem {

template <class S>
struct Vec3 {
  S x, y, z;

  friend Vec3 operator+(const Vec3& a, const Vec3& b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
  friend Vec3 operator-(const Vec3& a, const Vec3& b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
  friend Vec3 operator-(const Vec3& a) { return {-a.x, -a.y, -a.z}; }
  friend Vec3 operator*(const S& s, const Vec3& a) { return {s * a.x, s * a.y, s * a.z}; }
  friend Vec3 operator*(const Vec3& a, const S& s) { return {s * a.x, s * a.y, s * a.z}; }
};

template <class S>
S dot(const Vec3<S>& a, const Vec3<S>& b) {
  return a.x * b.x + a.y * b.y + a.z * b.z;
}
template <class S>
Vec3<S> cross(const Vec3<S>& a, const Vec3<S>& b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}

/// Element i of the array p as S = T, or elements i .. i + lanes as S = an xsimd batch of T:
/// the load of a test written once over the scalar type for a scan's whole batches and its tail.
template <class S, class T>
S load_lanes(const T* p, std::size_t i) noexcept {
  if constexpr (std::is_same_v<S, T>) return p[i];
  else return S::load_unaligned(p + i);
}

/// select(mask, a, b) for plain numbers; xsimd provides the batch overload, found by ADL.
template <class S>
  requires std::is_arithmetic_v<S>
S select(bool mask, S a, S b) {
  return mask ? a : b;
}
template <class M, class S>
Vec3<S> select(const M& mask, const Vec3<S>& a, const Vec3<S>& b) {
  using peendem::select;
  return {select(mask, a.x, b.x), select(mask, a.y, b.y), select(mask, a.z, b.z)};
}

}  // namespace peendem
