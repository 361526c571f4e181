// A dense random packing for the contact-kernel benchmarks, and a grid neighbour search over it.
// SI units. Jittered face-centred cubic lattice with nearest-neighbour distance a: each site
// moved by a uniform random vector in a ball of radius 0.12 a, radii uniform in
// a/2 * [0.955, 1.075]. Candidates: |x_i - x_j| < r_i + r_j + skin, skin = 0.47 a (a Verlet
// list reaching into the second lattice shell). This gives about 8 candidate pairs and 6 contacts
// (3 contact pairs) per particle, 39 % of candidates in contact, as in issue 4's reference.
// reference_third_packing: radii 1.5 % smaller and skin 0.50 a, 7.9 candidates per particle and
// exactly a third of them in contact at 1e4 (the reference's stated fraction).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

namespace contact_bench {

struct Packing {
  std::vector<double> x, y, z, radius;
  std::vector<std::uint32_t> first, second;  ///< i-major, i < j
  std::size_t contacts = 0;                  ///< pairs with r_i + r_j > |x_i - x_j|
};

/// radius_scale multiplies every radius; skin_fraction is the skin in units of a.
inline Packing dense_random_packing(std::size_t n, double spacing = 1e-3, unsigned seed = 1,
                                    double radius_scale = 1.0, double skin_fraction = 0.47) {
  Packing p;
  const double a = spacing, cube = a * std::sqrt(2.0);  // FCC cube edge for NN distance a
  std::size_t cells = 1;
  while (4 * cells * cells * cells < n) ++cells;
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1, 1), v(0, 1);
  const double basis[4][3] = {{0, 0, 0}, {0.5, 0.5, 0}, {0.5, 0, 0.5}, {0, 0.5, 0.5}};
  p.x.reserve(n), p.y.reserve(n), p.z.reserve(n), p.radius.reserve(n);
  // Lattice order (z slowest) keeps neighbours close in index, as a sorted store would.
  for (std::size_t iz = 0; iz < cells && p.x.size() < n; ++iz)
    for (std::size_t iy = 0; iy < cells && p.x.size() < n; ++iy)
      for (std::size_t ix = 0; ix < cells && p.x.size() < n; ++ix)
        for (int b = 0; b < 4 && p.x.size() < n; ++b) {
          double d[3];
          do {
            d[0] = u(rng), d[1] = u(rng), d[2] = u(rng);
          } while (d[0] * d[0] + d[1] * d[1] + d[2] * d[2] > 1);
          p.x.push_back(cube * (double(ix) + basis[b][0]) + 0.12 * a * d[0]);
          p.y.push_back(cube * (double(iy) + basis[b][1]) + 0.12 * a * d[1]);
          p.z.push_back(cube * (double(iz) + basis[b][2]) + 0.12 * a * d[2]);
          p.radius.push_back(radius_scale * (0.5 * a * (0.955 + 0.12 * v(rng))));
        }
  // Uniform grid, cell >= 2 r_max + skin: every candidate lies in the 27 cells around.
  const double skin = skin_fraction * a;
  const double rmax = *std::max_element(p.radius.begin(), p.radius.end());
  const double h = 2 * rmax + skin;
  const double lo = -a;  // jitter may move sites slightly below 0
  const std::size_t g = std::size_t(std::ceil((cube * double(cells) + 2 * a) / h)) + 1;
  auto cell_of = [&](double c) { return std::min(g - 1, std::size_t((c - lo) / h)); };
  std::vector<std::uint32_t> start(g * g * g + 1, 0), order(n);
  std::vector<std::size_t> cell(n);
  for (std::size_t i = 0; i < n; ++i) {
    cell[i] = (cell_of(p.z[i]) * g + cell_of(p.y[i])) * g + cell_of(p.x[i]);
    ++start[cell[i] + 1];
  }
  for (std::size_t c = 0; c < g * g * g; ++c) start[c + 1] += start[c];
  {
    std::vector<std::uint32_t> fill(start.begin(), start.end() - 1);
    for (std::size_t i = 0; i < n; ++i) order[fill[cell[i]]++] = std::uint32_t(i);
  }
  p.first.reserve(9 * n), p.second.reserve(9 * n);
  std::vector<std::uint32_t> mine;
  for (std::size_t i = 0; i < n; ++i) {
    mine.clear();
    const std::size_t cx = cell_of(p.x[i]), cy = cell_of(p.y[i]), cz = cell_of(p.z[i]);
    for (std::size_t zz = cz ? cz - 1 : 0; zz <= std::min(g - 1, cz + 1); ++zz)
      for (std::size_t yy = cy ? cy - 1 : 0; yy <= std::min(g - 1, cy + 1); ++yy)
        for (std::size_t xx = cx ? cx - 1 : 0; xx <= std::min(g - 1, cx + 1); ++xx) {
          const std::size_t c = (zz * g + yy) * g + xx;
          for (std::uint32_t s = start[c]; s < start[c + 1]; ++s) {
            const std::uint32_t j = order[s];
            if (j <= i) continue;
            const double dx = p.x[i] - p.x[j], dy = p.y[i] - p.y[j], dz = p.z[i] - p.z[j];
            const double range = p.radius[i] + p.radius[j];
            const double d2 = dx * dx + dy * dy + dz * dz;
            if (d2 < (range + skin) * (range + skin)) {
              mine.push_back(j);
              if (d2 < range * range) ++p.contacts;
            }
          }
        }
    std::sort(mine.begin(), mine.end());
    for (std::uint32_t j : mine) p.first.push_back(std::uint32_t(i)), p.second.push_back(j);
  }
  return p;
}

/// The packing with a third of the candidates in contact (see the header).
inline Packing reference_third_packing(std::size_t n) {
  return dense_random_packing(n, 1e-3, 1, 0.985, 0.50);
}

}  // namespace contact_bench
