// peendem/contact/restitution_map.hpp: the map from dimensionless damping alpha to the
// coefficient of restitution a normal law delivers, and its inverse.
//
// With F_n = F_e(delta) + alpha * damping_scale(delta) * v, scaling delta by d0 and time by t0
// (normal.hpp) turns every impact into the same equation, D'' = -(f(D) + alpha g(D) D'),
// D(0) = 0, D'(0) = 1, whose rebound speed |D'| at the end of contact is the CoR. It depends on
// alpha, on whether the force may pull (tension) and, for a discrete scheme, on the step in
// units of t0 and on where the first step falls relative to the touch. peendem's resolved
// contacts start exactly at the touch and take a fixed number of steps per elastic contact
// duration, so their discrete trajectory is the same for every impact: its CoR is computed
// here, with the very scheme they use (velocity Verlet, damping on the half-step velocity),
// once per (law, tension rule, steps) and inverted, which makes the delivered CoR exact at any
// step count. steps = 0 asks for the continuous-time map: adaptive fifth-order steps in
// variables that make the impact smooth (continuous_rebound), for laws that name them, else
// Richardson-extrapolated fine steps of the scheme.
#pragma once

#include <algorithm>
#include <cmath>
#include <map>
#include <memory>
#include <mutex>
#include <tuple>
#include <vector>

#include "peendem/core/error.hpp"

namespace peendem {

/// The universal dimensionless impact, advanced with the scheme of resolved contacts.
/// Returns the rebound speed in units of the impact speed.
template <class Normal>
double dimensionless_rebound(double alpha, bool no_tension, int steps_per_contact,
                             double* duration_out = nullptr, double* max_overlap_out = nullptr) {
  // Unit system: k = 1, m* = 1, v = 1, so t0 = d0 = 1.
  const double h = Normal::elastic_duration_in_time_scales / steps_per_contact;
  auto force = [&](double d, double v) {
    if (d <= 0) return 0.0;
    double f = Normal::elastic_force(1.0, d) + alpha * Normal::damping_scale(1.0, d) * v;
    return (no_tension && f < 0) ? 0.0 : f;
  };
  double d = 0, v = 1, a = 0, max_d = 0;  // v: approach speed; contact starts at d = 0
  long step = 0;
  const long max_steps = 1000L * steps_per_contact;
  for (; step < max_steps; ++step) {
    const double v_half = v + 0.5 * h * a;
    d += h * v_half;
    const double f = force(d, v_half);
    a = -f;
    v = v_half + 0.5 * h * a;
    max_d = std::max(max_d, d);
    if (v < 0 && (d <= 0 || (no_tension && f <= 0))) break;
  }
  if (duration_out) *duration_out = (step + 1) * h;
  if (max_overlap_out) *max_overlap_out = max_d;
  return -v;
}

namespace detail {

/// The dimensionless impact in variables that make it smooth, for normal laws with an
/// `impact_smoothing_power` m: the overlap D = u^m and a Sundman time tau, dt = u^(m-1) dtau:
///     du/dtau = v / m,  dv/dtau = -u^(m-1) (f(D) + alpha g(D) v),  dt/dtau = u^(m-1),
/// from u = 0, v = 1, t = 0. For Hertz (m = 4) the right-hand sides are the polynomials v / 4,
/// -(u^9 + alpha u^4 v) and u^3: smooth through the touch, where D'' = -(D^1.5 + alpha D^0.25 D')
/// is not (which limits any time-stepping scheme to first order there).
template <class Normal>
struct SmoothImpact {
  static constexpr int m = Normal::impact_smoothing_power;
  static_assert(m >= 1, "impact_smoothing_power: a positive integer");
  struct State {
    double u, v, t;
  };
  double alpha;
  bool no_tension;

  static double power(double u, int k) {
    double r = 1;
    for (int i = 0; i < k; ++i) r *= u;
    return r;
  }
  /// The normal force (before a no-tension clamp) at u and closing speed v.
  double force(double u, double v) const {
    const double overlap = power(u, m);
    return Normal::elastic_force(1.0, overlap) + alpha * Normal::damping_scale(1.0, overlap) * v;
  }
  State rate(const State& s) const {
    const double dt_dtau = power(s.u, m - 1);
    return {s.v / m, -dt_dtau * force(s.u, s.v), dt_dtau};
  }
  static State along(const State& s, double h, const State& k) {
    return {s.u + h * k.u, s.v + h * k.v, s.t + h * k.t};
  }
  /// Classic RK4 by h from s, whose rate is k1.
  State rk4(const State& s, const State& k1, double h) const {
    const State k2 = rate(along(s, h / 2, k1));
    const State k3 = rate(along(s, h / 2, k2));
    const State k4 = rate(along(s, h, k3));
    const auto mix = [&](double a, double b1, double b2, double b3, double b4) {
      return a + h / 6 * (b1 + 2 * b2 + 2 * b3 + b4);
    };
    return {mix(s.u, k1.u, k2.u, k3.u, k4.u), mix(s.v, k1.v, k2.v, k3.v, k4.v),
            mix(s.t, k1.t, k2.t, k3.t, k4.t)};
  }
  /// Two half steps extrapolated with the whole step (fifth order); `error`: the estimate of
  /// the half steps' error in u and v.
  State step(const State& s, double h, double& error) const {
    const State k1 = rate(s);
    const State whole = rk4(s, k1, h);
    const State mid = rk4(s, k1, h / 2);
    const State halves = rk4(mid, rate(mid), h / 2);
    error = std::max(std::abs(halves.u - whole.u), std::abs(halves.v - whole.v)) / 15;
    const auto extrapolate = [](double a, double b) { return a + (a - b) / 15; };
    return {extrapolate(halves.u, whole.u), extrapolate(halves.v, whole.v),
            extrapolate(halves.t, whole.t)};
  }
  /// Positive while the contact lasts, crossing zero where it ends: u (the overlap vanishes)
  /// or, when the force may not pull and there is damping, also f / g + alpha v (the force
  /// vanishes; g > 0).
  double contact_left(const State& s) const {
    if (!no_tension || !(alpha > 0)) return s.u;
    const double overlap = power(s.u, m), scale = Normal::damping_scale(1.0, overlap);
    const double elastic_per_scale = scale > 0 ? Normal::elastic_force(1.0, overlap) / scale : 0.0;
    return std::min(s.u, elastic_per_scale + alpha * s.v);
  }
};

}  // namespace detail

/// The continuous-time rebound speed (CoR) of the universal dimensionless impact, to ~1e-10:
/// adaptive fifth-order steps in the smooth variables of detail::SmoothImpact, the end of
/// contact located by the Illinois method on the last step's size. Needs the normal law's
/// `impact_smoothing_power`. If the contact has not ended after 100 elastic durations
/// (damping that holds the bodies together), returns minus the speed then (about zero).
template <class Normal>
double continuous_rebound(double alpha, bool no_tension, double* duration_out = nullptr) {
  using Impact = detail::SmoothImpact<Normal>;
  using State = typename Impact::State;
  const Impact impact{alpha, no_tension};
  constexpr double tolerance = 1e-10;  // per step, in u and v (both of order 1)
  const double longest = 100 * Normal::elastic_duration_in_time_scales;
  const auto ended = [&](const State& s) { return s.v < 0 && impact.contact_left(s) <= 0; };
  State s{0, 1, 0};
  double h = 1e-2;  // in tau
  for (int attempt = 0; attempt < 1000000 && s.t < longest; ++attempt) {
    double error;
    const State next = impact.step(s, h, error);
    const double grow = 0.9 * std::pow(tolerance / std::max(error, 1e-300), 0.2);
    if (!(error <= tolerance)) {  // also NaN: retry shorter
      h *= std::isfinite(grow) ? std::max(0.2, grow) : 0.2;
      continue;
    }
    if (!ended(next)) {
      s = next;
      h *= std::min(4.0, grow);
      continue;
    }
    // The end lies in (0, h] after s: Illinois on the step size, contact_left > 0 at a.
    double a = 0, left_a = impact.contact_left(s), b = h, left_b = impact.contact_left(next);
    State end = next;
    int kept = 0;  // side kept twice in a row: halve the other end's value
    for (int k = 0; k < 200 && b - a > 1e-15 * h && left_b < 0; ++k) {
      const double c = left_a > 0 ? b - left_b * (b - a) / (left_b - left_a) : 0.5 * (a + b);
      double ignored;
      const State at = impact.step(s, c, ignored);
      const double left = impact.contact_left(at);
      if (left <= 0 && at.v < 0) {
        b = c, left_b = left, end = at;
        if (kept == -1) left_a /= 2;
        kept = -1;
      } else {
        a = c, left_a = left;
        if (kept == 1) left_b /= 2;
        kept = 1;
      }
    }
    if (duration_out) *duration_out = end.t;
    return -end.v;
  }
  if (duration_out) *duration_out = s.t;
  return -s.v;
}

/// e(alpha) tabulated and inverted by monotone cubic (Fritsch-Carlson) interpolation in ln e.
class RestitutionMap {
public:
  static constexpr double smallest_restitution = 2e-3;

  template <class Normal>
  static RestitutionMap build(bool no_tension, int steps_per_contact) {
    RestitutionMap m;
    auto rebound = [&](double alpha) {
      if (steps_per_contact > 0) return dimensionless_rebound<Normal>(alpha, no_tension, steps_per_contact);
      if constexpr (requires { Normal::impact_smoothing_power; })
        return continuous_rebound<Normal>(alpha, no_tension);
      // Continuous time for a law without smooth variables: the scheme's CoR error is first
      // order in the step (the force law is not smooth at touch), so e(N) + (e(N) - e(N/2))
      // removes it.
      const double fine = dimensionless_rebound<Normal>(alpha, no_tension, 2048);
      const double coarse = dimensionless_rebound<Normal>(alpha, no_tension, 1024);
      return 2 * fine - coarse;
    };
    // Coarse nodes alpha = expm1(u), u uniform, then bisection wherever ln e changes by more
    // than max_step_log_e between neighbours: e(alpha) steepens without bound where the
    // damping approaches the value at which the rebound vanishes.
    const int coarse_nodes = 64;
    // The continuous-time map serves dt-sampled contacts, whose CoR the scheme misses by
    // percents, so it takes a coarser table: for Hertz its inverse delivers the CoR asked for
    // within 2e-5 relative with tension and 6.4e-5 without (e = 0.005 to 0.9999; the
    // interpolation's error, continuous_rebound's own is ~1e-10), and each builds in ~5 ms
    // (0.02 would give 4e-6 in 9-13 ms). The discrete maps stay fine: their CoR is the exact
    // claim.
    const double u_max = std::log1p(60.0);
    const double max_step_log_e = steps_per_contact > 0 ? 0.01 : 0.05;
    std::vector<std::pair<double, double>> nodes;  // (alpha, ln e), alpha increasing
    auto valid = [](double e) { return e > 0 && std::isfinite(e); };
    auto refine = [&](auto&& self, double a0, double l0, double a1, double l1, int depth) -> void {
      if (depth == 0 || std::abs(l1 - l0) <= max_step_log_e) return;
      if (std::max(l0, l1) < std::log(smallest_restitution)) return;  // below the useful range
      const double am = 0.5 * (a0 + a1), em = rebound(am);
      if (!valid(em)) return;
      const double lm = std::log(em);
      self(self, a0, l0, am, lm, depth - 1);
      nodes.emplace_back(am, lm);
      self(self, am, lm, a1, l1, depth - 1);
    };
    nodes.emplace_back(0.0, 0.0);
    for (int j = 1; j <= coarse_nodes; ++j) {
      const double alpha = std::expm1(u_max * j / coarse_nodes), e = rebound(alpha);
      if (!valid(e)) break;
      const double l = std::log(e);
      if (l >= nodes.back().second) break;  // monotone part only
      const auto [a0, l0] = nodes.back();
      refine(refine, a0, l0, alpha, l, 24);
      nodes.emplace_back(alpha, l);
      if (e < smallest_restitution) break;
    }
    for (const auto& [alpha, l] : nodes) {
      if (!m.log_e_.empty() && l >= m.log_e_.back()) continue;  // keep it strictly monotone
      m.alpha_.push_back(alpha);
      m.log_e_.push_back(l);
    }
    m.finish();
    return m;
  }

  /// The smallest CoR the map reaches (below it the damping would have to grow without bound).
  [[nodiscard]] double min_restitution() const { return std::exp(log_e_.back()); }

  /// alpha that delivers restitution e, e in [min_restitution(), 1].
  [[nodiscard]] double alpha(double restitution) const {
    require_in("restitution", restitution, min_restitution(), bound::closed, 1.0, bound::closed);
    const double x = std::log(restitution);
    // log_e_ decreases with the index.
    auto it = std::lower_bound(log_e_.begin(), log_e_.end(), x, std::greater<>());
    std::size_t j = std::clamp<std::size_t>(static_cast<std::size_t>(it - log_e_.begin()), 1,
                                            log_e_.size() - 1);
    const std::size_t i = j - 1;  // x in [log_e_[j], log_e_[i]]
    const double x0 = log_e_[i], x1 = log_e_[j], dx = x1 - x0;
    const double t = (x - x0) / dx;
    const double h00 = (1 + 2 * t) * (1 - t) * (1 - t), h10 = t * (1 - t) * (1 - t);
    const double h01 = t * t * (3 - 2 * t), h11 = t * t * (t - 1);
    return h00 * alpha_[i] + h10 * dx * slope_[i] + h01 * alpha_[j] + h11 * dx * slope_[j];
  }

  /// The CoR that damping alpha delivers (interpolated from the table, for reports).
  [[nodiscard]] double restitution(double alpha) const {
    auto it = std::lower_bound(alpha_.begin(), alpha_.end(), alpha);
    if (it == alpha_.begin()) return 1.0;
    if (it == alpha_.end()) return min_restitution();
    const std::size_t j = it - alpha_.begin(), i = j - 1;
    const double t = (alpha - alpha_[i]) / (alpha_[j] - alpha_[i]);
    return std::exp(log_e_[i] + t * (log_e_[j] - log_e_[i]));
  }

  /// One map per (law, tension rule, steps), built on first use, shared, thread-safe.
  template <class Normal>
  static const RestitutionMap& cached(bool no_tension, int steps_per_contact) {
    static std::mutex mutex;
    static std::map<std::pair<bool, int>, std::unique_ptr<RestitutionMap>> maps;
    std::lock_guard lock(mutex);
    auto& slot = maps[{no_tension, steps_per_contact}];
    if (!slot) slot = std::make_unique<RestitutionMap>(build<Normal>(no_tension, steps_per_contact));
    return *slot;
  }

private:
  void finish() {
    const std::size_t n = log_e_.size();
    std::vector<double> secant(n - 1);
    for (std::size_t i = 0; i + 1 < n; ++i)
      secant[i] = (alpha_[i + 1] - alpha_[i]) / (log_e_[i + 1] - log_e_[i]);
    slope_.assign(n, 0.0);
    slope_[0] = secant[0];
    slope_[n - 1] = secant[n - 2];
    for (std::size_t i = 1; i + 1 < n; ++i)  // Fritsch-Carlson: monotone, no overshoot
      slope_[i] = secant[i - 1] * secant[i] <= 0
                      ? 0.0
                      : 2.0 / (1.0 / secant[i - 1] + 1.0 / secant[i]);
  }
  std::vector<double> log_e_, alpha_, slope_;
};

}  // namespace peendem
