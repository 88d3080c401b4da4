#pragma once
// The chain of model/chain.hpp as a MuJoCo model (MJCF), so that a user can run the configured arm
// in MuJoCo and the test suite can check mskstab's kinematics, muscle paths and mass matrix against
// MuJoCo's (tests/io/test_mjcf.cpp).
//
// How the two map. The arm moves in MuJoCo's x-y plane; link i is a body whose frame sits at joint
// p_i with its x axis along the link (body pos = (L_{i-1}, 0, 0) in its parent), turned by a hinge
// about z at the body's origin, so qpos = theta (radians). Each link's inertial element holds its
// mass at its centre of mass with diaginertia (I, I, I): only the z component acts about z hinges.
// Joint damping is the viscosity, gravity is off (the paper's arm moves in a horizontal plane).
// Each muscle is a spatial tendon through sites (one per path point, on its body) and over cylinder
// geoms about z (a wrapping circle, collision off, its side point a sidesite), driven by a
// general actuator of gear -1: MuJoCo's tendon moment is dL/dq = -W^T (5), so a positive control,
// a pulling tension alpha, gives tau = W alpha (6).
#include <string>
#include <vector>

#include "mskstab/model/chain.hpp"

namespace mskstab::io {

// The MJCF text of the chain and its muscles (validated first: model::validate).
std::string to_mjcf(const model::Chain& chain, const std::vector<model::MusclePath>& muscles,
                    const std::string& name = "mskstab");

}  // namespace mskstab::io
