// Test helpers for peendem::invalid_argument: what a call's rejection says.
#pragma once

#include <doctest/doctest.h>

#include <string>

#include "peendem/core/error.hpp"

namespace peendem_test {

/// The message of the peendem::invalid_argument that f() throws; empty if it throws none.
template <class F>
std::string message_of(F&& f) {
  try {
    f();
  } catch (const peendem::invalid_argument& e) {
    return e.what();
  }
  return {};
}

/// The parameter named by the peendem::invalid_argument that f() throws (checked to appear in
/// the message too); "(no throw)" if it throws none.
template <class F>
std::string parameter_of(F&& f) {
  try {
    f();
  } catch (const peendem::invalid_argument& e) {
    CHECK(std::string(e.what()).find(e.parameter()) != std::string::npos);
    return e.parameter();
  }
  return "(no throw)";
}

/// "parameter|message" of the peendem::invalid_argument that f() throws; empty if none.
template <class F>
std::string parameter_and_message_of(F&& f) {
  try {
    f();
  } catch (const peendem::invalid_argument& e) {
    return e.parameter() + "|" + e.what();
  }
  return {};
}

}  // namespace peendem_test
