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
#include <filesystem>
#include <string>
#include <vector>

#include "mskstab/model/chain.hpp"

namespace mskstab::io {

// The MJCF text of the chain and its muscles (validated first: model::validate), each muscle a
// spatial tendon and a general actuator named by muscle_names (one per muscle, model's rules:
// model::require_muscle_names), or muscle1 .. muscle m when none are given.
std::string to_mjcf(const model::Chain& chain, const std::vector<model::MusclePath>& muscles,
                    const std::string& name = "mskstab", const std::vector<std::string>& muscle_names = {});

// An arm read from MJCF: the chain, one muscle per actuated tendon, and what was set aside.
struct MjcfArm {
  model::Chain chain;
  std::vector<model::MusclePath> muscles;
  std::vector<std::string> muscle_names;  // the tendons'
  std::vector<std::string> notes;         // what does not change the arm, ignored (one line each)
  // theta_i = qpos_i + joint_offsets[i] [rad]: zero unless a body's frame is turned about z or the
  // next joint is off its x axis (mskstab's link frames have x from joint to joint).
  std::vector<double> joint_offsets;
};

// Reads the planar subset of MJCF, as people write it: a chain of bodies under worldbody, each
// with one hinge joint about z at its origin, its frame turned about z or not (quat, axisangle,
// euler, xyaxes, zaxis) and the next body anywhere in its plane (mskstab's link frames have x along
// the link: joint_offsets say how the joint angles map), masses and inertias from <inertial>
// (diaginertia or fullinertia: the z component acts) or from the geoms, joint damping, <default>
// classes (class, childclass), angles in degrees or radians (<compiler angle>), sites, and spatial
// tendons through sites and over cylinder geoms (with sidesite), each driven by an actuator
// (general, motor, muscle: mskstab's muscles are ideal tension sources, so a muscle actuator's
// force-length-velocity model is set aside, with a note). The first body may sit anywhere in the
// plane: mskstab's base frame is put at its joint. What does not change the arm's kinematics,
// dynamics or muscle paths (lights, cameras, materials, visual and collision geoms, contact,
// solver options, joint limits, sensors, keyframes) is ignored and listed in `notes`; what would
// and is not supported (a joint other than a z hinge, a free or welded body, a branch, a frame
// tilted out of the plane, a fixed tendon, a sphere, a pulley, a joint actuator, equality
// constraints, joint stiffness, armature or friction) throws InputError naming the element and
// its line ("Invalid MJCF: arm.xml:12: <joint name="shoulder"> ...").
MjcfArm from_mjcf(const std::string& text, const std::string& source = "<string>");
MjcfArm read_mjcf(const std::filesystem::path& file);

}  // namespace mskstab::io
