#pragma once
// Forward sensitivities of the delayed closed loop with respect to its gains (issue 29): the
// derivatives, with respect to the values p of a gain schedule at its knots (or the constant gains),
// of the run's state and of smooth measures of it, for a gradient-based design (Ipopt).
//
// Method. The run is the simulator's fixed-step RK4 method of steps (ChainSimulator with
// solver.method = "rk4" and its solver.step, on the same breakpoints: the knots and the multiples of
// T), carried out on Eigen's AutoDiffScalar numbers whose derivative parts are seeded with the unit
// vectors of p. The closed loop's formulas are the simulator's own (internal/chain_loop.hpp,
// instantiated for that number type), the delayed state comes from the same cubic Hermite history,
// which holds the sensitivities beside the states. Forward-mode differentiation of an explicit
// Runge-Kutta step is that step applied to the variational equation, so the derivative parts obey
// RK4 on the sensitivity equation of the delay equation,
//   S'(t) = f_y S(t) + f_yd S(t - T) + f_p,   S = dy/dp, S(t) = 0 for t <= 0,
// with the delayed term's Jacobian f_yd acting on the delayed sensitivity, interpolated as the
// delayed state is. The gradients are exact for the discrete run (to rounding), and converge to
// those of the delay equation with the step as the states do.
//
// Objectives, over the steps' points (the trapezoidal rule for the integral):
//   tracking      int_0^t_f t^q phi(|x - x_d|^2) dt, the time-weighted squared error: phi(e2) = e2 [m^2]
//                 (ITSE at q = 1), or with a band b > 0 the smooth phi(e2) = ln(1 + exp(4 (e2 / b^2 - 1))) / 4
//                 [1], which counts the error outside the band and forgets it inside, as the settling
//                 time t_s(b) does; a larger q weighs the late error more
//   peak_tension  soft maximum of the applied tensions alpha_i(t_k), s ln sum exp((alpha - max) / s) + max
//                 [N]: at least their maximum and at most s ln(count) above it (s = soft_scale)
//   least_demand  soft minimum of the demanded tensions u_f + u_b before the clamp [N]: at most their
//                 minimum, at least s ln(count) below it; >= 0 means the clamp never acts
//   final_error   |x(t_f) - x_d|               [m]
// The soft extremes (Kreisselmeier-Steinhauser) are smooth upper and lower bounds of the extremes
// that the outcome measures report at the same points, so that a design constrained on them meets
// the true bound.
#include <cstddef>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "mskstab/simulation/chain_simulator.hpp"
#include "mskstab/stop.hpp"

namespace mskstab::simulation {

// The parameters p: the schedule's values at its knots (or far and near, for the error blend),
// those of gamma [N], then kp [N/m], then kv [N s/m] (of the gains it schedules); without a schedule,
// the controller's constant gamma, kp and kv (those its kind has), as one knot at t = 0.
struct ScheduleParameters {
  static constexpr int kMax = 32;  // the most parameters one run follows
  std::vector<double> knots;       // [s], or {0, 1} of the blend's closeness
  double error_scale = 0;          // e0 [m] of the error blend; 0: a time schedule
  bool gamma = false, kp = false, kv = false;
  Eigen::VectorXd values;  // p

  int knot_count() const { return static_cast<int>(knots.size()); }
  int size() const { return static_cast<int>(values.size()); }
  // "gamma[1]", ..., "kv[K]" (knots from 1), or "gamma[far]", "gamma[near]", ... (the blend)
  std::vector<std::string> names() const;
};

// The parameters of a controller. Throws InputError when it has none (kind ff with k_e), when kp or
// kv differ between the axes (p holds one value per gain), when the camera holds the feedback
// (controller.camera_rate > 0), or when there are more than kMax.
ScheduleParameters schedule_parameters(const control::ChainController& c);
// The controller with the parameters p (laid out as `of`): its schedule's values, and its own gains
// (and v_d, which is linear in gamma) the last of them.
control::ChainController with_parameters(const control::ChainController& c, const ScheduleParameters& of,
                                         const Eigen::VectorXd& p);

struct SmoothObjectives {
  static constexpr int kCount = 4;
  double tracking = 0;      // [m^2 s^(q+1)], with a band [s^(q+1)]
  double peak_tension = 0;  // [N]
  double least_demand = 0;  // [N]
  double final_error = 0;   // [m]
  static const char* name(int i);
  double operator[](int i) const;
};

struct SensitivityOptions {
  double soft_scale = 0.5;  // s of the soft extremes [N], in [1e-3, 100]
  double time_power = 1;    // q of tracking, in [0, 8]
  double band = 0;          // b of tracking [m], in [0, 1]; 0: the squared error itself
  void validate() const;    // throws InputError
};

// A run's smooth measures, without derivatives (the function the gradients belong to).
struct SmoothRun {
  SmoothObjectives objectives;  // where the run diverged: +inf, least_demand -inf
  Eigen::VectorXd final_state;  // y(t_f): theta, thetadot
  std::size_t steps = 0;
  std::string diverged;  // why the run ended before t_f (non-finite state, joint speed); empty: it did not
};

struct Sensitivities : SmoothRun {
  ScheduleParameters parameters;
  Eigen::MatrixXd gradient;                 // SmoothObjectives::kCount x p: d objective / d p (zero if diverged)
  Eigen::MatrixXd final_state_sensitivity;  // 2n x p: d y(t_f) / d p
};

// The run of `s` (its solver.step; any solver.method) with the sensitivities with respect to the
// parameters of its controller. Throws InputError as schedule_parameters, and Cancelled when `stop`
// is requested.
Sensitivities simulate_sensitivities(const ChainScenario& s, const SensitivityOptions& o = {},
                                     const StopToken& stop = {});
// The same run and measures in doubles: the reference of the gradient checks and the baseline of the
// speed comparison.
SmoothRun simulate_smooth(const ChainScenario& s, const SensitivityOptions& o = {}, const StopToken& stop = {});

}  // namespace mskstab::simulation
