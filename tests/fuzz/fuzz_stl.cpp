// libFuzzer target: the STL reader must either return a valid mesh or throw
// peendem::invalid_argument naming the "stl" parameter; never crash, leak or hit UB. A mesh it
// returns must answer contact queries with finite numbers.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "peendem/geometry/stl.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view bytes(reinterpret_cast<const char*>(data), size);
  try {
    const auto mesh = peendem::read_stl_from_memory<double>(bytes, "fuzz.stl");
    const Eigen::Vector3d centre = 0.5 * (mesh.min_corner() + mesh.max_corner());
    const double radius = 0.1 * (mesh.max_corner() - mesh.min_corner()).norm() + 1e-3;
    for (const auto& c : mesh.contacts(centre, radius))
      if (!std::isfinite(c.overlap)) __builtin_trap();
  } catch (const peendem::invalid_argument& e) {
    if (e.parameter().empty()) __builtin_trap();  // every rejection names what was wrong
  }
  return 0;
}
