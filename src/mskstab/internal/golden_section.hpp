#pragma once
// Golden-section search for the minimum of a unimodal function on an interval, shared by the
// potential scan (minima along the box edges) and the simulator (overshoot on the dense solution).
#include <algorithm>
#include <cmath>

namespace mskstab {

struct LineMinimum {
  double x;  // argmin
  double f;  // f(x)
};

// Shrinks [a, b] by the golden ratio, one new evaluation per step, until b - a <= tol max(1, |b|);
// returns the better of the last two interior points.
template <class F>
LineMinimum golden_section_minimize(F f, double a, double b, double tol) {
  constexpr double r = 0.6180339887498949;  // (sqrt 5 - 1) / 2
  double c = b - r * (b - a), d = a + r * (b - a), fc = f(c), fd = f(d);
  while (b - a > tol * std::max(1.0, std::abs(b))) {
    if (fc <= fd) {
      b = d;
      d = c;
      fd = fc;
      c = b - r * (b - a);
      fc = f(c);
    } else {
      a = c;
      c = d;
      fc = fd;
      d = a + r * (b - a);
      fd = f(d);
    }
  }
  return fc <= fd ? LineMinimum{c, fc} : LineMinimum{d, fd};
}

}  // namespace mskstab
