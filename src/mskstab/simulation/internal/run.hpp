#pragma once
// The parts of a run that Simulator and BatchSimulator share (simulation/simulator.cpp).
#include <string>
#include <vector>

#include "mskstab/simulation/internal/closed_loop.hpp"
#include "mskstab/simulation/simulator.hpp"

namespace mskstab::simulation::internal {

// What the loop applied at one stored point (the outcome measures' tensions and clamp time).
struct PointRecord {
  double alpha_max, alpha_min, demand_min;
  bool clamped;
};
PointRecord record_of(const LoopOutputs& outputs);
// Sets up `loop` for the run (interpolant check, how far its feedback history goes) and returns its
// solver options; fills the camera frames and the breakpoints of the run.
DdeOptions prepare_run(const Scenario& scenario, ClosedLoop& loop, std::vector<double>& frames,
                       std::vector<double>& breakpoints);
// The observer's test of each stored point (the `stored`-th): a finite state and joint speeds within
// the bound; `reason` says why not. Polls `stop` every 4096 points.
bool point_is_sound(double t, const ArmState& y, std::size_t stored, double max_speed, std::string& reason,
                    const StopToken& stop);
// The end point x (1), its velocity xdot = J thetadot (2) and the error |x - x_d| at each stored
// point of a run: what the outcome measures read of the points.
struct PointKinematics {
  std::vector<Vec2> x, xdot;
  std::vector<double> error;
  void resize(std::size_t n) {
    x.resize(n);
    xdot.resize(n);
    error.resize(n);
  }
};
// Point by point (BatchSimulator computes the same, bitwise, eight points at a time).
void point_kinematics(const model::ArmParameters& arm, const History<4>& history, const Vec2& x_d, PointKinematics& k);
// The outcome measures of a finished run (out.stats and out.reason set) from its history, the
// record of each of its points and their kinematics; mid_error is a workspace.
void measure_outcome(const Scenario& scenario, const History<4>& history, const std::vector<PointRecord>& records,
                     PointKinematics& kinematics, Outcome& out, std::vector<double>& mid_error);

}  // namespace mskstab::simulation::internal
