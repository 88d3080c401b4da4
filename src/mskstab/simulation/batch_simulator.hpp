#pragma once
// Many runs at once, one per SIMD lane: what a map of thousands of start points spends its time
// on, at the cost of a few runs.
//
// One evaluation of the right-hand side is a chain of dependent operations (sine and cosine, six
// square roots and divisions, a 2 x 2 solve) that keeps the core waiting on latencies, about 70 ns.
// Eight independent runs side by side fill those waits: the lanes of BatchSimulator evaluate eight
// right-hand sides in about the time of one (simulation::arm_rhs on packed doubles). Every lane is
// its own run, with its own time, step size, rejections, breakpoints and histories; lanes never
// share a step, so a run's result does not depend on the runs beside it. Each lane repeats exactly
// the arithmetic of Simulator::run (Boost.Odeint's Dormand-Prince stages, error norm and step
// control, the interpolation check, the delayed feedback), so a run in a batch is bitwise the run
// alone (tests/simulation/test_batch_simulator.cpp). A lane that finishes takes the next run.
//
// Runs with RK4, or whose muscles lack the packed form, or whose arm differs from the batch's
// first, or with a gain schedule (control/schedule.hpp), are run one by one by a Simulator; so is
// every run of a build where the lanes would not repeat the scalar arithmetic or would not pay
// (other than GCC on x86-64 with Eigen's baseline SSE2 code: see batch_simulator.cpp).
#include <cstddef>
#include <memory>
#include <span>
#include <vector>

#include "mskstab/simulation/simulator.hpp"

namespace mskstab::simulation {

class BatchSimulator {
 public:
  static constexpr int kLanes = 8;
  struct LaneSet;  // the runs in the lanes, opaque (batch_simulator.cpp)
  BatchSimulator();
  ~BatchSimulator();
  BatchSimulator(BatchSimulator&&) noexcept;
  BatchSimulator& operator=(BatchSimulator&&) noexcept;

  // outcomes[i] = Simulator().run(scenarios[i]), bitwise (a NaN that a run blown up to a non-finite
  // state carries into a measure is a NaN in both, not always of the same sign and payload: the
  // compiler may order the operands of a sum either way); the spans have the same length. The
  // scenarios must outlive the call (they are not validated here: see simulate()).
  // `stop` is polled every few thousand steps of each run (Cancelled).
  void run(std::span<const Scenario> scenarios, std::span<Outcome> outcomes, const StopToken& stop = {});
  // How many runs of the last call the lanes took (the others went one by one): what the tests of
  // bitwise equality assert, so that they cannot pass by comparing the one-by-one path with itself.
  std::size_t lane_runs() const { return lane_runs_; }

 private:
  std::unique_ptr<LaneSet> lanes_;
  Simulator one_by_one_;
  std::size_t lane_runs_ = 0;
};

}  // namespace mskstab::simulation
