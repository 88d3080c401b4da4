#pragma once
// The tension clamp at the target (issue 24; README, "Convergence regions").
//
// Where a feedforward tension v_d_i sits at the clamp's lower end 0 (FB: u_f = 0, so every tension
// is zero at x_d), the clamp acts in every neighbourhood of the target, and the linearisation of
// linearization.hpp, whose roots and delay margins stability/roots certifies, is the UNCLAMPED
// arm's. To first order in the error e = theta - theta_d (W, Jhat, J frozen at theta_d; the rest is
// of higher order because u_b is already O(e)), the tensions applied near such a target are
//   alpha = v_d + P_N u + P_Z max(u, 0),  u = -Jhat f,  f = Kp J e(t - T) + Kv J e'(t - T)    (16)
// with Z the muscles at the clamp's end, N the others and P_Z, P_N the projections on them. From
// max(u, 0) = (u + |u|) / 2 and W Jhat = J^T (10):
//   tau = W (alpha - v_d) = -L f + phi(f),  L = J^T - W P_Z Jhat / 2,  phi(f) = W P_Z |Jhat f| / 2.
// For FB (Z = every muscle) L = J^T / 2: the clamped arm is the unclamped one with half its gains
// (one muscle of each antagonist pair pulls), plus phi. phi vanishes when the muscles come in
// exactly antagonistic pairs (w_j = -w_i gives u_j = -u_i, so W |u| = 0); otherwise it is piecewise
// linear and positively homogeneous, |phi(f)| <= gamma |f|.
//
// Two answers follow.
//  - The mean-gain linearisation M e'' + D e' + K e + L Kv J e'(t - T) + L Kp J e(t - T) = 0, the
//    "half-gain picture": its certified roots and delay margins (exact when phi = 0).
//  - A bound: with G(s) = e^{-sT} (Kp + s Kv) J Delta_L(s)^-1 the map from a torque to f, if the
//    mean-gain system is stable at T and gamma ||G||_inf < 1, the small-gain theorem (a stable LTI
//    loop closed through a memoryless nonlinearity of gain gamma) makes the clamped arm's target
//    locally asymptotically stable at T. gamma is maximised over the unit circle of f and ||G||_inf
//    over a logarithmic frequency grid refined by golden-section search: numerical, not certified.
#include <optional>
#include <vector>

#include "mskstab/control/controller.hpp"
#include "mskstab/model/arm_model.hpp"
#include "mskstab/stability/delay_margins.hpp"
#include "mskstab/stability/linearization.hpp"
#include "mskstab/stability/roots.hpp"

namespace mskstab::stability {

struct ClampedTarget {
  bool clamp_acts = false;           // the clamp is on and some v_d_i sits at its lower end
  bool at_upper_end = false;         // some v_d_i at tension_max instead: not analysed here
  std::vector<int> clamped_muscles;  // Z, numbered from 1
  LinearDelaySystem mean_gain;       // Bv = L Kv J, Bp = L Kp J
  Roots roots;                       // of mean_gain at the controller's delay
  DelayMargins margins;              // of mean_gain over [0, t_max]
  double sector_gain = 0;            // gamma = max |phi(f)| / |f| [m]
  double hinf_norm = 0;              // ||G||_inf at the controller's delay (NaN unless mean_gain is stable there) [1/m]
  bool small_gain = false;           // mean_gain stable at T and gamma ||G||_inf < 1
  // The largest delay of the scan below which the small-gain test holds at every scanned delay,
  // from T = 0 in steps of scan_step up to the mean-gain margin (or t_max); empty when it fails at
  // the first [s].
  std::optional<double> small_gain_delay;
  double scan_step = 0;  // [s]
};

// The analysis at the controller's target; only clamp_acts and at_upper_end are set when the clamp
// does not act there. `t_max` bounds the delay scans [s].
ClampedTarget clamped_target(const model::ArmModel& model, const control::Controller& controller,
                             const RootOptions& roots, double t_max);
// The same at the controller's delay only (no margins, no scan over delays): what a convergence map
// needs for its evidence (region/convergence.hpp).
ClampedTarget clamped_target_at_delay(const model::ArmModel& model, const control::Controller& controller,
                                      const RootOptions& roots);

// gamma of phi(f) = W P_Z |Jhat f| / 2 for the muscles `clamped` (0-based), by a scan of the unit circle
// refined by golden-section search [m].
double clamp_sector_gain(const Mat26& W, const Mat62& Jhat, const std::vector<int>& clamped);

// ||G||_inf of G(s) = e^{-sT} (Kp + s Kv) J Delta(s)^-1 for the system `sys` (its Bv, Bp) [1/m].
double clamp_loop_hinf(const LinearDelaySystem& sys, const Mat2& J, const Vec2& kp, const Vec2& kv);

}  // namespace mskstab::stability
