// examples/common/exit_code.hpp: the examples' one way of ending on an error. A program's
// run() returns its exit code; any exception (peendem::invalid_argument naming the parameter
// and its range, a config error naming the key, simulation_error from a guard, I/O) becomes one
// line "PROGRAM: error: WHAT" on stderr and exit code 2.
#pragma once

#include <exception>
#include <iostream>

namespace peendem_examples {

/// run() or, if it throws, 2 after printing the error (when `report`: under MPI only the root
/// rank reports, since every rank fails together).
template <class Run>
int exit_code_of(const char* program, Run&& run, bool report = true) {
  try {
    return run();
  } catch (const std::exception& e) {
    if (report) std::cerr << program << ": error: " << e.what() << '\n';
  }
  return 2;
}

}  // namespace peendem_examples
