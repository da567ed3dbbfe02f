#pragma once
// The project's exception types. Contract violations (wrong shapes, NaN/Inf,
// an unstable A where a stable one is required, unreadable files) throw;
// iterative outcomes (no convergence) are reported in result structs.

#include <cstdio>
#include <stdexcept>
#include <string>

namespace ase {

/// Bad input: the message names the function, the argument and the problem.
class InvalidInput : public std::invalid_argument {
 public:
  explicit InvalidInput(const std::string& what) : std::invalid_argument(what) {}
};

/// A numerical kernel failed (LAPACK info != 0, a singular pencil, ...).
class NumericalError : public std::runtime_error {
 public:
  explicit NumericalError(const std::string& what) : std::runtime_error(what) {}
};

/// A cooperative cancellation request was honoured.
class Cancelled : public std::runtime_error {
 public:
  explicit Cancelled(const std::string& what) : std::runtime_error(what) {}
};

/// A number for an error message: %.6g ("1e-05", "137.2", "nan").
inline std::string format_number(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

}  // namespace ase
