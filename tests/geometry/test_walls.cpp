// Plane, Rectangle and Box contacts against hand-computed values, and Box against the nearest
// point of a densely sampled surface.
#include <doctest/doctest.h>

#include "support/invalid_argument.hpp"

#include <cmath>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include <xsimd/xsimd.hpp>

#include "peendem/geometry/walls.hpp"

using peendem::Box;
using peendem::BoxFace;
using peendem::Plane;
using peendem::Rectangle;

namespace {
template <class T>
using V3 = Eigen::Matrix<T, 3, 1>;

using peendem_test::parameter_and_message_of;

template <class T>
void check_vector(const V3<T>& actual, const V3<T>& expected, double tolerance) {
  for (int i = 0; i < 3; ++i) CHECK(double(actual[i]) == doctest::Approx(double(expected[i])).epsilon(tolerance));  // components near 0: absolute
}
}  // namespace

TEST_CASE_TEMPLATE("plane: overlap, normal and point by hand", T, double, float) {
  // Plane z = 1, normal given unnormalised.
  const Plane<T> plane(V3<T>(0, 0, 1), V3<T>(0, 0, 2));
  CHECK(plane.normal() == V3<T>(0, 0, 1));
  const auto c = plane.contact(V3<T>(T(0.3), T(-0.2), T(1.25)), T(0.5));
  CHECK(c.touching());
  CHECK(double(c.overlap) == doctest::Approx(0.25).epsilon(1e-6).scale(0));
  check_vector<T>(c.normal, V3<T>(0, 0, 1), 1e-6);
  check_vector<T>(c.point, V3<T>(T(0.3), T(-0.2), T(1)), 1e-6);
  // Centre behind: the half-space is solid, overlap = r + depth.
  CHECK(double(plane.contact(V3<T>(5, 5, T(0.5)), T(0.25)).overlap) == doctest::Approx(0.75).epsilon(1e-6).scale(0));
  // Out of contact: minus the gap.
  const auto far = plane.contact(V3<T>(0, 0, 3), T(0.5));
  CHECK_FALSE(far.touching());
  CHECK(double(far.overlap) == doctest::Approx(-1.5).epsilon(1e-6).scale(0));

  // Tilted plane through the origin, normal (1,1,0)/sqrt2; centre (1,2,7): s = 3/sqrt2.
  const Plane<T> tilted(V3<T>::Zero(), V3<T>(1, 1, 0));
  const auto t = tilted.contact(V3<T>(1, 2, 7), T(3));
  CHECK(double(t.overlap) == doctest::Approx(3 - 3 / std::sqrt(2.0)).epsilon(1e-6).scale(0));
  check_vector<T>(t.point, V3<T>(T(-0.5), T(0.5), T(7)), 1e-6);
}

TEST_CASE("plane and rectangle validate their input") {
  using V = V3<double>;
  CHECK(parameter_and_message_of([] { Plane<double>(V::Zero(), V::Zero()); }).rfind("normal|normal = (0, 0, 0)", 0) == 0);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  CHECK(parameter_and_message_of([&] { Plane<double>(V::Zero(), V(nan, 0, 1)); }).rfind("normal|", 0) == 0);
  CHECK(parameter_and_message_of([&] { Plane<double>(V(0, nan, 0), V(0, 0, 1)); }).rfind("point|", 0) == 0);
  CHECK(parameter_and_message_of([] { Rectangle<double>(V::Zero(), V(0, 0, 1), V(0, 0, 3), 1, 1); })
            .rfind("u_axis|", 0) == 0);
  CHECK(parameter_and_message_of([] { Rectangle<double>(V::Zero(), V(0, 0, 1), V(1, 0, 0), -1, 1); })
            .find("half_width_u = -1 is outside the allowed range") != std::string::npos);
  CHECK(parameter_and_message_of([] { Rectangle<double>(V::Zero(), V(0, 0, 1), V(1, 0, 0), 1, 0); })
            .rfind("half_width_v|", 0) == 0);
  CHECK(parameter_and_message_of([] { Box<double>(V(0, 0, 0), V(1, 0, 1)); }).rfind("max_corner|", 0) == 0);
  CHECK(parameter_and_message_of([&] { Box<double>(V(nan, 0, 0), V(1, 1, 1)); }).rfind("min_corner|", 0) == 0);
}

TEST_CASE_TEMPLATE("rectangle: face, edge and corner regions by hand", T, double, float) {
  // 4 x 2 rectangle in z = 0, u along x (given with a normal component, removed), v = y.
  const Rectangle<T> rect(V3<T>::Zero(), V3<T>(0, 0, 1), V3<T>(1, 0, 5), 2, 1);
  check_vector<T>(rect.u_axis(), V3<T>(1, 0, 0), 1e-6);
  check_vector<T>(rect.v_axis(), V3<T>(0, 1, 0), 1e-6);

  const auto face = rect.contact(V3<T>(T(1.5), T(-0.5), T(0.4)), T(1));
  CHECK(face.feature == Rectangle<T>::face_feature);
  CHECK(double(face.overlap) == doctest::Approx(0.6).epsilon(1e-6).scale(0));
  check_vector<T>(face.point, V3<T>(T(1.5), T(-0.5), 0), 1e-6);

  // Beyond the +u edge: nearest point (2, 0.5, 0), distance sqrt(0.3^2 + 0.4^2) = 0.5.
  const auto edge = rect.contact(V3<T>(T(2.3), T(0.5), T(0.4)), T(1));
  CHECK(edge.feature == 3 * 2 + 1);
  CHECK(double(edge.overlap) == doctest::Approx(0.5).epsilon(1e-6).scale(0));
  check_vector<T>(edge.normal, V3<T>(T(0.6), 0, T(0.8)), 1e-6);
  check_vector<T>(edge.point, V3<T>(2, T(0.5), 0), 1e-6);

  // Beyond the (+u, +v) corner: offset (0.3, 0.4, 1.2), distance 1.3.
  const auto corner = rect.contact(V3<T>(T(2.3), T(1.4), T(1.2)), T(1.5));
  CHECK(corner.feature == 3 * 2 + 2);
  CHECK(double(corner.overlap) == doctest::Approx(0.2).epsilon(1e-5).scale(0));
  check_vector<T>(corner.normal, V3<T>(T(0.3 / 1.3), T(0.4 / 1.3), T(1.2 / 1.3)), 1e-6);
  check_vector<T>(corner.point, rect.corner(2), 1e-6);

  // Behind, within the extent: solid like a plane. Behind, beyond an edge: the edge.
  CHECK(double(rect.contact(V3<T>(0, 0, T(-0.2)), T(0.5)).overlap) == doctest::Approx(0.7).epsilon(1e-6).scale(0));
  const auto behind_edge = rect.contact(V3<T>(-2.3, 0, -0.4), T(1));
  CHECK(behind_edge.feature == 0 * 3 + 1);
  check_vector<T>(behind_edge.normal, V3<T>(T(-0.6), 0, T(-0.8)), 1e-6);
}

TEST_CASE_TEMPLATE("box: faces, edges, corners and the push-out from inside by hand", T, double, float) {
  // The paper's 30 mm target cube, top face at z = 0.
  const Box<T> box(V3<T>(T(-0.015), T(-0.015), T(-0.030)), V3<T>(T(0.015), T(0.015), 0));
  const T r = T(0.29e-3);

  const auto top = box.contact(V3<T>(T(0.001), T(0.002), T(0.2e-3)), r);
  CHECK(top.feature == Box<T>::feature_of(BoxFace::plus_z));
  CHECK(double(top.overlap) == doctest::Approx(0.09e-3).epsilon(1e-4).scale(0));
  check_vector<T>(top.normal, V3<T>(0, 0, 1), 1e-6);
  check_vector<T>(top.point, V3<T>(T(0.001), T(0.002), 0), 1e-6);

  // Over the +x top edge: offset (0.12, 0, 0.16) mm, distance 0.2 mm.
  const auto edge = box.contact(V3<T>(T(0.01512), T(0.003), T(0.16e-3)), r);
  CHECK(edge.feature == 9 * 2 + 3 * 1 + 2);
  CHECK(double(edge.overlap) == doctest::Approx(0.09e-3).epsilon(1e-3).scale(0));
  check_vector<T>(edge.normal, V3<T>(T(0.6), 0, T(0.8)), 1e-4);

  // Off the (-x, -y, top) corner: offset (-1, -2, 2) * 0.05 mm, distance 0.15 mm.
  const auto corner = box.contact(V3<T>(T(-0.01505), T(-0.0151), T(0.1e-3)), r);
  CHECK(corner.feature == 9 * 0 + 3 * 0 + 2);
  CHECK(double(corner.overlap) == doctest::Approx(0.14e-3).epsilon(1e-3).scale(0));
  check_vector<T>(corner.normal, V3<T>(T(-1.0 / 3), T(-2.0 / 3), T(2.0 / 3)), 1e-4);
  check_vector<T>(corner.point, V3<T>(T(-0.015), T(-0.015), 0), 1e-6);

  // Inside, 1 mm below the top and 5 mm from +y: out through the top, overlap r + 1 mm.
  const auto inside = box.contact(V3<T>(0, T(0.010), T(-0.001)), r);
  CHECK(inside.feature == Box<T>::feature_of(BoxFace::plus_z));
  CHECK(double(inside.overlap) == doctest::Approx(0.29e-3 + 1e-3).epsilon(1e-4).scale(0));
  check_vector<T>(inside.normal, V3<T>(0, 0, 1), 1e-6);
  check_vector<T>(inside.point, V3<T>(0, T(0.010), 0), 1e-6);
  // Inside, nearest face -y.
  const auto side = box.contact(V3<T>(0, T(-0.0149), T(-0.010)), r);
  CHECK(side.feature == Box<T>::feature_of(BoxFace::minus_y));
  check_vector<T>(side.normal, V3<T>(0, -1, 0), 1e-6);

  CHECK_FALSE(box.contact(V3<T>(0, 0, T(0.3e-3)), r).touching());
}

TEST_CASE("box: face_at names the face a point is on, ties to the top") {
  const Box<double> box(V3<double>(0, 0, 0), V3<double>(1, 2, 3));
  CHECK(box.face_at({0.5, 1, 3}) == BoxFace::plus_z);
  CHECK(box.face_at({0.5, 1, 0}) == BoxFace::minus_z);
  CHECK(box.face_at({1, 1, 1}) == BoxFace::plus_x);
  CHECK(box.face_at({0, 1, 1}) == BoxFace::minus_x);
  CHECK(box.face_at({0.5, 2, 1}) == BoxFace::plus_y);
  CHECK(box.face_at({0.5, 0, 1}) == BoxFace::minus_y);
  CHECK(box.face_at({1, 1, 3}) == BoxFace::plus_z);    // top edge
  CHECK(box.face_at({1, 2, 3}) == BoxFace::plus_z);    // top corner
  CHECK(box.face_at({1, 2, 1.5}) == BoxFace::plus_x);  // vertical edge: x before y
  CHECK(box.face_at({0.5, 1, 3.1}) == BoxFace::plus_z);  // just above
  CHECK(box.face_at({1.4, 1, 2.9}) == BoxFace::plus_x);  // beside, below the top
  CHECK(box.face_at({0.5, 1.9, 1.5}) == BoxFace::plus_y);  // inside, nearest y = 2
  for (int f = 0; f < 6; ++f) {
    const auto face = static_cast<BoxFace>(f);
    const std::uint32_t id = Box<double>::feature_of(face);
    int outside_axes = 0;
    for (const std::uint32_t k : {id / 9, id / 3 % 3, id % 3}) outside_axes += k != 1;
    CHECK(outside_axes == 1);
    CHECK(Box<double>::normal_of(face).norm() == 1);
  }
}

// Independent check: the distance to the surface is the distance to the nearest of a dense
// set of surface samples (spacing h: sampled distance exceeds the true one by at most h/sqrt2),
// and the returned point is on the surface and no farther than any sample.
TEST_CASE("box: gap() is minus the contact's overlap outside, the same for an xsimd batch") {
  // Centres around and inside a box, one at a time and eight (or the batch's lanes) at a
  // time: outside, gap() is the distance to the surface less the radius, as contact() gives
  // it; inside, minus the radius; every lane of gap_of on a batch equals gap() within a few
  // roundings of the distance (the compiler may fuse the batch's multiply-adds otherwise than
  // the scalar's); a NaN coordinate gives NaN.
  using V = V3<double>;
  using B = xsimd::batch<double>;
  constexpr double eps = std::numeric_limits<double>::epsilon();
  const Box<double> box(V(-0.4, 0.1, -1), V(0.6, 0.9, 0));
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-1.5, 1.5);
  alignas(64) double x[B::size], y[B::size], z[B::size], r[B::size], gaps[B::size];
  int outside = 0;
  for (int trial = 0; trial < 64; ++trial) {
    for (std::size_t k = 0; k < B::size; ++k) {
      x[k] = u(rng), y[k] = u(rng), z[k] = u(rng), r[k] = 0.05 + 0.01 * double(k);
      const V c(x[k], y[k], z[k]);
      const double gap = box.gap(c, r[k]);
      const bool inside = (c.array() > V(-0.4, 0.1, -1).array()).all() &&
                          (c.array() < V(0.6, 0.9, 0).array()).all();
      outside += !inside;
      if (inside) CHECK(gap == -r[k]);
      else CHECK(gap == doctest::Approx(-box.contact(c, r[k]).overlap).epsilon(1e-12).scale(0));
    }
    box.gap_of(B::load_aligned(x), B::load_aligned(y), B::load_aligned(z), B::load_aligned(r))
        .store_aligned(gaps);
    for (std::size_t k = 0; k < B::size; ++k) {
      const double gap = box.gap(V(x[k], y[k], z[k]), r[k]);
      CHECK(std::abs(gaps[k] - gap) <= 8 * eps * (std::abs(gap) + r[k]));
    }
  }
  CHECK(outside > 64);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  CHECK(std::isnan(box.gap(V(nan, 0.5, 1), 0.1)));
  CHECK(std::isnan(box.gap(V(0, 0.5, nan), 0.1)));
  CHECK(xsimd::any(xsimd::isnan(box.gap_of(B(0.0), B(nan), B(1.0), B(0.1)))));
}

TEST_CASE("box: contact matches brute-force sampling of the surface") {
  using V = V3<double>;
  const V lo(-0.4, 0.1, -1), hi(0.6, 0.9, 0);
  const Box<double> box(lo, hi);
  const int n = 160;
  std::vector<V> samples;
  for (int axis = 0; axis < 3; ++axis)
    for (const double side : {lo[axis], hi[axis]})
      for (int i = 0; i <= n; ++i)
        for (int j = 0; j <= n; ++j) {
          V p;
          const int a = (axis + 1) % 3, b = (axis + 2) % 3;
          p[axis] = side;
          p[a] = lo[a] + (hi[a] - lo[a]) * i / n;
          p[b] = lo[b] + (hi[b] - lo[b]) * j / n;
          samples.push_back(p);
        }
  const double h = 1.0 / n;  // largest spacing (the unit edge)
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-0.3, 1.3);
  int inside_count = 0, outside_count = 0;
  for (int trial = 0; trial < 150; ++trial) {
    const V c(lo[0] + (hi[0] - lo[0]) * u(rng), lo[1] + (hi[1] - lo[1]) * u(rng),
              lo[2] + (hi[2] - lo[2]) * u(rng));
    const double r = 0.2;
    const auto contact = box.contact(c, r);
    double nearest = std::numeric_limits<double>::infinity();
    V nearest_sample = V::Zero();
    for (const V& s : samples)
      if (const double d = (c - s).norm(); d < nearest) nearest = d, nearest_sample = s;
    const bool inside = (c.array() > lo.array()).all() && (c.array() < hi.array()).all();
    inside_count += inside, outside_count += !inside;
    const double distance = (c - contact.point).norm();
    // The point lies on the surface: inside the closed box, on at least one face plane.
    CHECK(((contact.point.array() >= lo.array() - 1e-12) && (contact.point.array() <= hi.array() + 1e-12)).all());
    CHECK(((contact.point - lo).cwiseAbs().minCoeff() < 1e-12 || (contact.point - hi).cwiseAbs().minCoeff() < 1e-12));
    CHECK(distance <= nearest + 1e-12);
    CHECK(distance >= nearest - h);
    CHECK(contact.overlap == doctest::Approx(inside ? r + distance : r - distance).epsilon(1e-12).scale(0));
    CHECK(contact.normal.norm() == doctest::Approx(1).epsilon(1e-12).scale(0));
    // The normal points from the wall toward the centre outside, outward (away from it) inside.
    const V expected = inside ? V(contact.point - c) : V(c - contact.point);
    CHECK((contact.normal - expected / expected.norm()).norm() < 1e-9);
    CHECK((nearest_sample - contact.point).norm() <= h);
  }
  CHECK(inside_count > 10);
  CHECK(outside_count > 10);
}
