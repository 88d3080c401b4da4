#pragma once
// The parts of a run that Simulator and BatchSimulator share (simulation/simulator.cpp).
#include <string>
#include <vector>

#include "mskstab/simulation/internal/closed_loop.hpp"
#include "mskstab/simulation/internal/outcome.hpp"
#include "mskstab/simulation/simulator.hpp"

namespace mskstab::simulation::internal {

PointRecord record_of(const LoopOutputs& outputs);
// Sets up `loop` for the run (interpolant check, how far its feedback history goes) and returns its
// solver options; fills the camera frames and the breakpoints of the run.
DdeOptions prepare_run(const Scenario& scenario, ClosedLoop& loop, std::vector<double>& frames,
                       std::vector<double>& breakpoints);
// Point by point (BatchSimulator computes the same, bitwise, eight points at a time).
void point_kinematics(const model::ArmParameters& arm, const History<4>& history, const Vec2& x_d, PointKinematics& k);
// internal::measure_outcome (internal/outcome.hpp) for the paper's arm.
void measure_outcome(const Scenario& scenario, const History<4>& history, const std::vector<PointRecord>& records,
                     PointKinematics& kinematics, Outcome& out, std::vector<double>& mid_error);

}  // namespace mskstab::simulation::internal
