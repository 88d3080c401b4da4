#pragma once
// A smooth quadratic in (kp, kv, gamma) with one active linear constraint, for the back ends; the
// optimum by hand: a = (kp - 20)/10, c = (gamma - 150)/100, a + c <= -0.5 => a = c = -0.25, so
// kp = 17.5, gamma = 125, kv = 5, objective 0.125.
#include <cmath>

#include "mskstab/design/problem.hpp"

namespace mskstab::design::test {

inline Problem quadratic() {
  Problem p;
  p.names = {"kp", "kv", "gamma"};
  p.lower = {1, 0.5, 20};
  p.upper = {100, 30, 400};
  p.start = {12, 2.5, 200};
  p.objective = [](const Vector& x) {
    return std::pow((x[0] - 20) / 10, 2) + std::pow((x[1] - 5) / 2, 2) + std::pow((x[2] - 150) / 100, 2);
  };
  p.constraint_names = {"kp/10 + gamma/100 <= 3"};
  p.constraints = [](const Vector& x, Vector& g) { g = {x[0] / 10 + x[2] / 100 - 3}; };
  return p;
}

inline const Vector kQuadraticOptimum{17.5, 5.0, 125.0};

}  // namespace mskstab::design::test
