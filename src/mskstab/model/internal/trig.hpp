#pragma once
// The inline form of model::Trig(theta), for the simulator's hot path (simulation/): the public
// constructor is out of line and calls it, so both compute the same numbers, bitwise.
#include "mskstab/model/arm.hpp"
#include "mskstab/model/internal/sincos.hpp"

namespace mskstab::model::internal {

// model::Trig(theta): both angles in one SIMD pass of the fast sine, below one ulp.
inline Trig trig(const Vec2& theta) {
  const double th[2] = {theta[0], theta[1]};
  double s[2], c[2];
  sincos2(th, s, c);
  return Trig(s[0], c[0], s[1], c[1]);
}

}  // namespace mskstab::model::internal
