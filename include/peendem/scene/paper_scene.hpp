// peendem/scene/paper_scene.hpp: the paper's shot-peening scene (shared/reference/scene.md) as
// scene settings and nozzle parameters, for benchmarks and for users who start from it. SI
// units; angles in degrees.
//
// The paper's values: 0.58 mm steel shots, 8 mm nozzle 20 mm from the target, 9.25 kg/min,
// shot-shot CoR 0.5, a step of dt_fraction (default 20 %) of the Rayleigh step. Settings the
// paper leaves open, as peendem's examples choose them: friction 0.3 (both kinds), no gravity,
// the target the 30 mm steel cube with its top face at z = 0 (faces, edges, corners), the
// nozzle aimed at the origin, and shots removed once they leave a box around face and nozzle
// (2 mm beyond the nozzle's rim) or sink a shot diameter below the top face.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cstddef>

#include "peendem/core/material.hpp"
#include "peendem/core/time_step.hpp"
#include "peendem/emit/circular_nozzle.hpp"
#include "peendem/scene/simulation.hpp"

namespace peendem {

template <class T = double>
struct PaperScene {
  SceneSettings<T> settings;
  CircularNozzleParameters<T> nozzle;
};

/// The paper's scene for `shots` shots at `speed` (m/s) and `angle_of_attack` (degrees, 90 =
/// normal). Throws peendem::invalid_argument (from the nozzle) on bad values.
template <class T = double>
PaperScene<T> paper_scene(T speed = T(100), T angle_of_attack = T(90), std::size_t shots = 10000,
                          T dt_fraction = T(0.2)) {
  using Vector3 = Eigen::Matrix<T, 3, 1>;
  require_in("dt_fraction", dt_fraction, T(0), bound::open, T(1), bound::closed);
  PaperScene<T> scene;
  scene.nozzle = paper_nozzle_parameters<T>(speed, angle_of_attack);
  const CircularNozzle<T> probe(scene.nozzle);  // validates; gives the exit point
  const T radius = scene.nozzle.shot_radius;
  SceneSettings<T>& s = scene.settings;
  s.time_step = dt_fraction * rayleigh_time_step(radius, Material<T>::steel());
  s.target = Box<T>(Vector3(T(-15e-3), T(-15e-3), T(-30e-3)), Vector3(T(15e-3), T(15e-3), T(0)));
  s.shot_target_friction = s.shot_shot_friction = T(0.3);
  s.shot_shot_restitution = T(0.5);
  s.influence_radius = T(2) * radius;
  s.shot_limit = shots;
  const T margin = T(0.5) * scene.nozzle.inner_diameter + T(2e-3);
  const Vector3 exit = probe.exit_point();
  s.domain_lower = Vector3(std::min(T(-15e-3), exit.x() - margin),
                           std::min(T(-15e-3), exit.y() - margin), T(-2) * radius);
  s.domain_upper = Vector3(std::max(T(15e-3), exit.x() + margin),
                           std::max(T(15e-3), exit.y() + margin), exit.z() + margin);
  return scene;
}

}  // namespace peendem
