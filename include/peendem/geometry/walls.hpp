// peendem/geometry/walls.hpp: analytic rigid walls a sphere can touch: Plane, Rectangle, Box.
// SI units (m). Each `contact(centre, radius)` returns a WallContact (wall_contact.hpp) for any
// sphere: overlap > 0 in contact, minus the gap otherwise. Scalar T only (double, float): the
// region tests branch, so these are not written for SIMD batches; Box's branch-free gap alone
// is (gap_of, for the multi-rate sort's pass over every shot).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cstdint>
#include <limits>

#include "peendem/core/error.hpp"
#include "peendem/core/lanes.hpp"
#include "peendem/geometry/wall_contact.hpp"

namespace peendem {

/// Infinite plane through `point` with unit `normal`; the half-space behind it (opposite the
/// normal) is solid, however deep: a centre behind it has overlap r + depth, pushed out along
/// the normal. Feature id: always 0.
template <class T = double>
class Plane {
public:
  using Vector3 = Eigen::Matrix<T, 3, 1>;

  /// `normal` need not be unit length (it is normalised) but must be finite and non-zero.
  Plane(const Vector3& point, const Vector3& normal)
      : point_(point), normal_(detail::require_direction("normal", normal)) {
    detail::require_finite_vector("point", point);
  }

  [[nodiscard]] const Vector3& point() const noexcept { return point_; }
  [[nodiscard]] const Vector3& normal() const noexcept { return normal_; }
  /// Distance of x in front of the plane (negative behind).
  [[nodiscard]] T signed_distance(const Vector3& x) const { return normal_.dot(x - point_); }

  [[nodiscard]] WallContact<T> contact(const Vector3& centre, T radius) const {
    return detail::contact_with_face(centre, radius, normal_, signed_distance(centre), 0);
  }
  /// Minus contact(centre, radius).overlap, without the contact's other parts.
  [[nodiscard]] T gap(const Vector3& centre, T radius) const {
    return signed_distance(centre) - radius;
  }

private:
  Vector3 point_, normal_;
};

/// Finite rectangle: `centre`, unit `normal`, in-plane axis u (the component of `u_axis`
/// perpendicular to the normal, normalised), v = normal x u, half-widths along u and v.
/// Within its extent it acts as a Plane (one-sided: behind is solid). Beyond its edges the
/// contact is with the nearest point of its border (edge line or corner), on either side.
/// Feature id = 3 ku + kv with ku, kv = 0 below, 1 within, 2 above the extent along u, v:
/// 4 = the face, 1 3 5 7 = edges, 0 2 6 8 = corners.
template <class T = double>
class Rectangle {
public:
  using Vector3 = Eigen::Matrix<T, 3, 1>;
  static constexpr std::uint32_t face_feature = 4;

  Rectangle(const Vector3& centre, const Vector3& normal, const Vector3& u_axis, T half_width_u,
            T half_width_v)
      : centre_(centre),
        normal_(detail::require_direction("normal", normal)),
        half_width_u_(half_width_u),
        half_width_v_(half_width_v) {
    detail::require_finite_vector("centre", centre);
    const Vector3 u_unit = detail::require_direction("u_axis", u_axis);
    const Vector3 in_plane = u_unit - u_unit.dot(normal_) * normal_;
    if (!(in_plane.norm() > detail::geometric_tolerance<T>()))
      detail::throw_out_of_range("u_axis", detail::format_vector(u_axis),
                                 "directions not parallel to the normal");
    u_ = in_plane.normalized();
    v_ = normal_.cross(u_);
    require_positive("half_width_u", half_width_u);
    require_positive("half_width_v", half_width_v);
  }

  [[nodiscard]] const Vector3& centre() const noexcept { return centre_; }
  [[nodiscard]] const Vector3& normal() const noexcept { return normal_; }
  [[nodiscard]] const Vector3& u_axis() const noexcept { return u_; }
  [[nodiscard]] const Vector3& v_axis() const noexcept { return v_; }
  [[nodiscard]] T half_width_u() const noexcept { return half_width_u_; }
  [[nodiscard]] T half_width_v() const noexcept { return half_width_v_; }
  /// Corner k = (±u, ±v): 0 (-,-), 1 (+,-), 2 (+,+), 3 (-,+) (counter-clockwise seen from the front).
  [[nodiscard]] Vector3 corner(int k) const {
    const T su = (k == 1 || k == 2) ? T(1) : T(-1), sv = k >= 2 ? T(1) : T(-1);
    return centre_ + su * half_width_u_ * u_ + sv * half_width_v_ * v_;
  }

  [[nodiscard]] WallContact<T> contact(const Vector3& centre, T radius) const {
    const Vector3 relative = centre - centre_;
    const T a = relative.dot(u_), b = relative.dot(v_), s = relative.dot(normal_);
    const std::uint32_t ku = region(a, half_width_u_), kv = region(b, half_width_v_);
    if (ku == 1 && kv == 1) return detail::contact_with_face(centre, radius, normal_, s, face_feature);
    const Vector3 closest = centre_ + std::clamp(a, -half_width_u_, half_width_u_) * u_ +
                            std::clamp(b, -half_width_v_, half_width_v_) * v_;
    return detail::contact_with_point(centre, radius, closest, normal_, 3 * ku + kv);
  }

private:
  static std::uint32_t region(T x, T half_width) { return x < -half_width ? 0 : (x > half_width ? 2 : 1); }

  Vector3 centre_, normal_, u_, v_;
  T half_width_u_, half_width_v_;
};

/// The faces of a Box, named by their outward normals.
enum class BoxFace : std::uint8_t { minus_x, plus_x, minus_y, plus_y, minus_z, plus_z };

/// Solid axis-aligned box [min_corner, max_corner] (the paper's target: a 30 mm steel cube).
/// Centre outside: contact with the nearest surface point (face, edge or corner). Centre inside
/// (or on the surface): pushed out through the nearest face, overlap = r + depth.
/// Feature id = 9 kx + 3 ky + kz with k = 0 below min, 1 within, 2 above max along each axis:
/// faces have one k != 1, edges two, corners three (13, all within, never occurs);
/// `feature_of(face)` gives a face's id.
template <class T = double>
class Box {
public:
  using Vector3 = Eigen::Matrix<T, 3, 1>;

  Box(const Vector3& min_corner, const Vector3& max_corner)
      : min_(min_corner), max_(max_corner) {
    detail::require_finite_vector("min_corner", min_corner);
    detail::require_finite_vector("max_corner", max_corner);
    if (!(min_corner.array() < max_corner.array()).all())
      throw invalid_argument("max_corner", "max_corner = " + detail::format_vector(max_corner) +
                                               " is outside the allowed range: each component "
                                               "above min_corner = " +
                                               detail::format_vector(min_corner));
  }

  [[nodiscard]] const Vector3& min_corner() const noexcept { return min_; }
  [[nodiscard]] const Vector3& max_corner() const noexcept { return max_; }

  /// Outward unit normal of a face.
  [[nodiscard]] static Vector3 normal_of(BoxFace face) {
    const int f = static_cast<int>(face);
    Vector3 n = Vector3::Zero();
    n[f / 2] = (f % 2) ? T(1) : T(-1);
    return n;
  }
  [[nodiscard]] static constexpr std::uint32_t feature_of(BoxFace face) noexcept {
    const int f = static_cast<int>(face);
    std::uint32_t k[3] = {1, 1, 1};
    k[f / 2] = (f % 2) ? 2 : 0;
    return 9 * k[0] + 3 * k[1] + k[2];
  }

  /// The face a point on the surface lies on; for a point off the surface, the face nearest to
  /// it. Ties (edges, corners) go to the first of +z, -z, +x, -x, +y, -y, so an impact on the
  /// top edge counts on the top face.
  [[nodiscard]] BoxFace face_at(const Vector3& point) const {
    BoxFace best = BoxFace::plus_z;
    T best_distance2 = std::numeric_limits<T>::infinity();
    for (const BoxFace face : face_priority) {
      const int f = static_cast<int>(face), axis = f / 2;
      Vector3 on_face = point.cwiseMax(min_).cwiseMin(max_);
      on_face[axis] = (f % 2) ? max_[axis] : min_[axis];
      const T d2 = (point - on_face).squaredNorm();
      if (d2 < best_distance2) best_distance2 = d2, best = face;
    }
    return best;
  }

  [[nodiscard]] WallContact<T> contact(const Vector3& centre, T radius) const {
    std::uint32_t k[3];
    for (int i = 0; i < 3; ++i) k[i] = centre[i] < min_[i] ? 0 : (centre[i] > max_[i] ? 2 : 1);
    if (k[0] == 1 && k[1] == 1 && k[2] == 1) {
      const BoxFace face = face_at(centre);  // inside: the face of least depth
      const Vector3 n = normal_of(face);
      const int f = static_cast<int>(face), axis = f / 2;
      const T depth = (f % 2) ? max_[axis] - centre[axis] : centre[axis] - min_[axis];
      return detail::contact_with_face(centre, radius, n, -depth, feature_of(face));
    }
    const Vector3 closest = centre.cwiseMax(min_).cwiseMin(max_);
    // Outside, the centre is never on the surface; the fallback normal is never used.
    // (gap() below computes the same distance alone.)
    return detail::contact_with_point(centre, radius, closest, Vector3(Vector3::UnitZ()),
                                      9 * k[0] + 3 * k[1] + k[2]);
  }

  /// Minus contact(centre, radius).overlap for a centre outside the box, without the contact's
  /// other parts (the cheap test the scene's loops run first); for a centre inside, -radius,
  /// above the true gap but below every threshold >= 0 such a test uses. Flattened, so that the
  /// scene's loops have it inline (GCC 12 called the Eigen norm of its first form out of line,
  /// ~20 instructions a call).
  [[nodiscard, gnu::flatten]] T gap(const Vector3& centre, T radius) const {
    return gap_of<T>(centre.x(), centre.y(), centre.z(), radius);
  }
  /// gap() of spheres (x, y, z, radius) as S = T or an xsimd batch of T: the centre clamped to
  /// the box (max then min, ordered as std::max / std::min order them, so a NaN coordinate stays
  /// NaN), the distance to it as the square root of the three squares' sum, less the radius.
  /// One formula for both; a batch's last bit may differ from a scalar's where the compiler
  /// fuses their multiply-adds differently.
  template <class S>
  [[nodiscard]] S gap_of(const S& x, const S& y, const S& z, const S& radius) const {
    using std::sqrt;
    const auto beyond = [](const S& c, T low, T high) {
      const S above_low = select(c < S(low), S(low), c);           // std::max(c, low)
      return c - select(S(high) < above_low, S(high), above_low);  // ... std::min(., high)
    };
    const S dx = beyond(x, min_.x(), max_.x()), dy = beyond(y, min_.y(), max_.y());
    const S dz = beyond(z, min_.z(), max_.z());
    return sqrt(dx * dx + dy * dy + dz * dz) - radius;
  }

private:
  static constexpr std::array<BoxFace, 6> face_priority = {BoxFace::plus_z,  BoxFace::minus_z,
                                                           BoxFace::plus_x,  BoxFace::minus_x,
                                                           BoxFace::plus_y,  BoxFace::minus_y};
  Vector3 min_, max_;
};

}  // namespace peendem
