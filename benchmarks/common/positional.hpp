// benchmarks/common/positional.hpp: positional arguments of the plain benchmark programs,
// checked: a value that is not a number in its range ends the program with the usage line and
// exit code 2 (so `scene_throughput --help` no longer runs zero shots).
#pragma once

#include <cstdio>
#include <cstdlib>
#include <string>

namespace peendem_bench {

/// argv[k] as a number in [lo, hi], or `fallback` when absent.
inline double positional(int argc, char** argv, int k, double fallback, double lo, double hi,
                         const char* name, const char* usage) {
  if (argc <= k) return fallback;
  char* end = nullptr;
  const double v = std::strtod(argv[k], &end);
  if (end == argv[k] || *end != '\0' || !(v >= lo && v <= hi)) {
    std::fprintf(stderr, "%s: %s = '%s' must be a number in [%g, %g]\nusage: %s\n", argv[0], name,
                 argv[k], lo, hi, usage);
    std::exit(2);
  }
  return v;
}

}  // namespace peendem_bench
