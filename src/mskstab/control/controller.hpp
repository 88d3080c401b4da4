#pragma once
// The paper's controller (11)-(16): alpha = u_f + u_b, with the feedforward internal force
// u_f = v_d (12)-(13) and the delayed task-space PD visual feedback u_b (16), then the tension
// clamp of docs/model.md (muscles only pull).
#include <limits>
#include <optional>
#include <string>
#include <type_traits>
#include <vector>

#include "mskstab/control/feedback_formulas.hpp"
#include "mskstab/control/gain_limits.hpp"
#include "mskstab/control/schedule.hpp"
#include "mskstab/enum_names.hpp"
#include "mskstab/fields.hpp"
#include "mskstab/model/arm_model.hpp"
#include "mskstab/model/planar_arm.hpp"

namespace mskstab::control {

// The three controllers compared in the paper (Table IV).
enum class ControllerKind { FbFf, Ff, Fb };
inline bool has_feedforward(ControllerKind k) { return k != ControllerKind::Fb; }
inline bool has_feedback(ControllerKind k) { return k != ControllerKind::Ff; }

// One controller's gains. Kp and Kv are diagonal (16); k_e, when given, replaces gamma [1..1] (13).
struct Gains {
  Vec2 kp = Vec2::Zero();                  // diagonal of Kp [N/m], > 0 where feedback is used
  Vec2 kv = Vec2::Zero();                  // diagonal of Kv [N s/m], > 0 where feedback is used
  double gamma = 0.0;                      // feedforward gain (13) [N], > 0 where feedforward is used
  std::optional<std::vector<double>> k_e;  // any vector of (12), one entry per muscle [N]; overrides gamma

  // k_e on the paper's six muscles: gamma [1..1] (13), or k_e (six entries: Setup::validate checks it).
  Vec6 feedforward_vector() const {
    if (!k_e) return model::uniform_k_e(gamma);
    require(k_e->size() == 6, "Invalid controller: k_e has {} entries; the paper's arm has six muscles.", k_e->size());
    return Eigen::Map<const Vec6>(k_e->data());
  }
  // The fields the controller `kind` uses: Kp, Kv with feedback; gamma, k_e with feedforward.
  template <class A>
  void describe(A& a, ControllerKind kind) {
    if (has_feedback(kind)) {
      a.numbers(
          "kp", kp,
          Doc("N/m", open_closed(0, kMaxKp).with_note("Kp positive definite"), "diagonal of Kp").one_number_sets_all());
      a.numbers("kv", kv,
                Doc("N s/m", open_closed(0, kMaxKv).with_note("Kv positive definite"), "diagonal of Kv")
                    .one_number_sets_all());
    }
    if (has_feedforward(kind)) {
      // With k_e given gamma is unused (k_e replaces it), so any value in the bounds is accepted.
      a.number("gamma", gamma,
               {"N", k_e ? closed(-kMaxForce, kMaxForce) : open_closed(0, kMaxForce),
                "feedforward gain of k_e = gamma [1..1] (13)"});
      a.optional_numbers(
          "k_e", k_e,
          Doc("N", closed(-kMaxForce, kMaxForce), "any vector of (12), one entry per muscle; replaces gamma")
              .with_example("[200, 200, 200, 200, 200, 200]"));
    }
  }
};

struct ControllerOptions {
  ControllerKind kind = ControllerKind::FbFf;                     // which gains below are used
  Gains fbff{Vec2(12, 12), Vec2(2.5, 2.5), 200.0, std::nullopt};  // Table IV, FB+FF
  Gains ff{Vec2::Zero(), Vec2::Zero(), 350.0, std::nullopt};      // Table IV, FF
  Gains fb{Vec2(80, 80), Vec2(10, 10), 0.0, std::nullopt};        // Table IV, FB
  double delay = 0.3;                                             // T, delay of the camera signal [s], >= 0
  bool clamp = true;  // clamp tensions to [0, tension_max] (docs/model.md, departure 3)
  double tension_max = std::numeric_limits<double>::infinity();  // upper clamp [N], > 0
  double camera_rate = 0.0;  // frame rate [Hz]; 0 = ideal (continuous) camera, else > 0
  ScheduleOptions schedule;  // gains as functions of time (control/schedule.hpp); none by default

  const Gains& gains() const { return gains_of(kind); }
  Gains& gains() { return const_cast<Gains&>(gains_of(kind)); }
  const Gains& gains_of(ControllerKind k) const;
  // The gains whose feedforward (feedback) term the analyses use: the configured controller's when
  // it has that term, else FB+FF's.
  const Gains& feedforward_gains() const { return has_feedforward(kind) ? gains() : fbff; }
  const Gains& feedback_gains() const { return has_feedback(kind) ? gains() : fbff; }
  void validate() const;  // throws InputError naming the field
  template <class A>
  void describe(A& a) {
    a.choice("kind", kind, {"", {}, "\"fbff\" (FB+FF), \"ff\" (feedforward only) or \"fb\" (feedback only)"});
    a.number("delay", delay, {"s", non_negative(), "T, camera delay; solver.step must not exceed it"});
    a.boolean("clamp", clamp, {"", {}, "clamp tensions to [0, tension_max] (muscles only pull)"});
    a.number(
        "tension_max", tension_max,
        Doc("N", positive().or_infinite("no upper limit"), "upper tension limit of the clamp").with_example("500.0"));
    a.number("camera_rate", camera_rate,
             {"Hz", non_negative(), "camera frame rate; 0 = ideal camera, else sample-and-hold frames"});
    a.table("fbff", "Table IV, FB+FF", [&](auto& t) { fbff.describe(t, ControllerKind::FbFf); });
    a.table("ff", "Table IV, FF", [&](auto& t) { ff.describe(t, ControllerKind::Ff); });
    a.table("fb", "Table IV, FB", [&](auto& t) { fb.describe(t, ControllerKind::Fb); });
    a.table("schedule",
            "gains of controller.kind as functions of the time since the start or of the measured error (issue 29); "
            "none by default",
            [&](auto& t) { schedule.describe(t); });
  }
};

// A controller resolved for one target: everything the closed loop needs, nothing more.
struct Controller {
  ControllerKind kind = ControllerKind::FbFf;
  Vec2 x_d = Vec2::Zero();      // desired end point [m]
  Vec2 theta_d = Vec2::Zero();  // desired joint angles [rad]
  Vec6 v_d = Vec6::Zero();      // u_f = v_d (12) [N]; zero without feedforward
  Vec2 kp = Vec2::Zero();       // zero without feedback
  Vec2 kv = Vec2::Zero();
  double delay = 0.3;
  bool clamp = true;
  double tension_max = std::numeric_limits<double>::infinity();
  double camera_rate = 0.0;
  std::optional<Schedule> schedule;  // gains of time (control/schedule.hpp); none: the gains above

  bool feedback() const { return has_feedback(kind); }
};

// Resolves the options at target x_d on the given branch. Throws InputError when the target is
// unreachable, when W loses rank there, or when a feedforward v_d is not positive.
Controller make_controller(const model::ArmModel& model, const ControllerOptions& options, const Vec2& x_d,
                           model::Branch branch);

// The Eigen faces of control/feedback_formulas.hpp, which holds the formulas.

// Task-space PD force of (16) from the (delayed) end point and velocity: Kp (x - x_d) + Kv xdot.
// C is Controller or ChainController (below), as for the clamp's functions.
// The same with the gains given (a schedule's at the present time).
inline Vec2 feedback_force(const Vec2& kp_, const Vec2& kv_, const Vec2& x_d_, const Vec2& x, const Vec2& xdot) {
  const double kp[2] = {kp_[0], kp_[1]}, kv[2] = {kv_[0], kv_[1]}, x_d[2] = {x_d_[0], x_d_[1]};
  const double xx[2] = {x[0], x[1]}, xd[2] = {xdot[0], xdot[1]};
  double f[2];
  formulas::feedback_force(kp, kv, x_d, xx, xd, f);
  return {f[0], f[1]};
}
template <class C>
Vec2 feedback_force(const C& c, const Vec2& x, const Vec2& xdot) {
  return feedback_force(c.kp, c.kv, c.x_d, x, xdot);
}

// u_b = -Jhat(theta) f (16), with Jhat = W^T (W W^T)^-1 J^T (10) evaluated at the delayed theta.
inline Vec6 feedback_tension(const Mat26& W, const Mat2& J, const Vec2& f) {
  double w[2][6], j[2][2], ub[6];  // the formulas' arrays: W[row][muscle], J[row][column]
  for (int i = 0; i < 6; ++i) w[0][i] = W(0, i), w[1][i] = W(1, i);
  for (int r = 0; r < 2; ++r) j[r][0] = J(r, 0), j[r][1] = J(r, 1);
  const double ff[2] = {f[0], f[1]};
  formulas::feedback_tension(w, j, ff, ub);
  return Eigen::Map<const Vec6>(ub);
}

// u_b (16) split by the delayed velocity: u_b = a + B thetadot with a = -Jhat Kp (x - x_d) and
// B = -Jhat Kv J, and their rates along thetadot (formulas::feedback_split).
struct FeedbackSplit {
  Vec6 a, a_rate;
  Mat62 B, B_rate;
};
inline FeedbackSplit feedback_split(const Mat26& W, const Mat26& Wdot, const Mat2& J, const Mat2& Jdot,
                                    const Vec2& x_error, const Vec2& xdot, const Vec2& kp, const Vec2& kv) {
  const double e[2] = {x_error[0], x_error[1]}, xd[2] = {xdot[0], xdot[1]};
  const double p[2] = {kp[0], kp[1]}, v[2] = {kv[0], kv[1]};
  double w[2][6], wd[2][6], j[2][2], jd[2][2], value[18], rate[18];
  for (int i = 0; i < 6; ++i) w[0][i] = W(0, i), w[1][i] = W(1, i), wd[0][i] = Wdot(0, i), wd[1][i] = Wdot(1, i);
  for (int r = 0; r < 2; ++r) j[r][0] = J(r, 0), j[r][1] = J(r, 1), jd[r][0] = Jdot(r, 0), jd[r][1] = Jdot(r, 1);
  formulas::feedback_split(w, wd, j, jd, e, xd, p, v, value, rate);
  FeedbackSplit s;
  s.a = Eigen::Map<const Vec6>(value);
  s.B = Eigen::Map<const Mat62>(value + 6);  // column-major, as the arrays
  s.a_rate = Eigen::Map<const Vec6>(rate);
  s.B_rate = Eigen::Map<const Mat62>(rate + 6);
  return s;
}

// The interval of apply_clamp: [0, tension_max] with the clamp, the whole line without it.
struct ClampBounds {
  double lo, hi;
};
template <class C>
ClampBounds clamp_bounds(const C& c) {
  constexpr double inf = std::numeric_limits<double>::infinity();
  return c.clamp ? ClampBounds{0.0, c.tension_max} : ClampBounds{-inf, inf};
}
// The tension applied to the arm: alpha clamped to [0, tension_max] when the clamp is on.
// Returns true when any component was cut.
template <class C, class V>
bool apply_clamp(const C& c, V& alpha) {
  if (!c.clamp) return false;
  const ClampBounds b = clamp_bounds(c);
  bool cut = false;
  using D = std::remove_cvref_t<decltype(alpha[0])>;  // double, or an AutoDiffScalar (sensitivities)
  for (int i = 0; i < int(alpha.size()); ++i) {
    const D a = alpha[i];
    if (a < b.lo || a > b.hi) [[unlikely]] {  // the branch keeps the usual, unclamped case cheap
      alpha[i] = formulas::clamp(a, D(b.lo), D(b.hi));
      cut = true;
    }
  }
  return cut;
}

// The muscles whose tension the clamp cuts at the target or within every neighbourhood of it: with
// the clamp on, those with v_d_i at or outside [lo, hi] of clamp_bounds (FB has v_d = 0: every
// muscle). Where any is, the clamp is active however small the error, the closed loop is not
// smooth at the target, and its linearisation (stability/linearization.hpp, which omits the clamp)
// describes the unclamped arm only.
template <class C>
std::vector<int> muscles_clamped_at_target(const C& c) {
  std::vector<int> out;
  if (!c.clamp) return out;
  const ClampBounds b = clamp_bounds(c);
  for (int i = 0; i < int(c.v_d.size()); ++i)
    if (!(c.v_d[i] > b.lo && c.v_d[i] < b.hi)) out.push_back(i);
  return out;
}
template <class C>
bool clamp_active_at_target(const C& c) {
  return !muscles_clamped_at_target(c).empty();
}
// What the linearisation at the target describes: "unclamped arm (the tension clamp is active at the
// target: v_d_i = 0 for muscles 1, 2, 3, 4, 5, 6)" where the clamp is active there (muscles numbered
// from 1), else "arm" (the clamp is off, or inactive near the target).
std::string linearisation_describes(const Controller& c);

// The controller (11)-(16) on any planar arm (model/planar_arm.hpp), resolved at a target posture:
// u_f = v_d = (I - W+ W) k_e (8), (12) at theta_d, u_b = -W+ J^T {Kp (x - x_d) + Kv xdot} (10), (16),
// with W+ = W^T (W W^T)^-1 (7) for any m > n and W of full row rank n at the target.
struct ChainController {
  ControllerKind kind = ControllerKind::FbFf;
  Vec2 x_d = Vec2::Zero();             // desired end point [m]
  model::JointVector<double> theta_d;  // desired posture [rad] (model::reaching_posture)
  model::MuscleVector<double> v_d;     // [N]; zero without feedforward
  double gamma = 0.0;                  // [N] of v_d = (I - W+ W) gamma [1..1]; 0 with k_e or no feedforward
  Vec2 kp = Vec2::Zero(), kv = Vec2::Zero();
  double delay = 0.3;
  bool clamp = true;
  double tension_max = std::numeric_limits<double>::infinity();
  double camera_rate = 0.0;
  std::optional<Schedule> schedule;  // gains of time (control/schedule.hpp); none: the gains above

  bool feedback() const { return has_feedback(kind); }
};

std::string linearisation_describes(const ChainController& c);

// The feedforward vector k_e of (12) on `arm`: gamma [1..1] (13), or the gains' k_e, which must have
// one entry per muscle (throws InputError naming the key otherwise); zero without feedforward.
model::MuscleVector<double> chain_feedforward_vector(const model::PlanarArm& arm, ControllerKind kind,
                                                     const Gains& gains);
// Throws InputError unless W (at theta) has full row rank n (singular-value ratio above 1e-8).
void require_full_rank(const model::PlanarArm& arm, const model::MuscleJacobianMatrix<double>& W,
                       const model::JointVector<double>& theta);

// Resolves the options on `arm` at target x_d reached in posture theta_d. Throws InputError when W
// loses rank at theta_d or a feedforward v_d is not positive in every muscle.
ChainController make_chain_controller(const model::PlanarArm& arm, const ControllerOptions& options, const Vec2& x_d,
                                      const model::JointVector<double>& theta_d);

}  // namespace mskstab::control

MSKSTAB_ENUM_NAMES(mskstab::control::ControllerKind, {mskstab::control::ControllerKind::FbFf, "fbff"},
                   {mskstab::control::ControllerKind::Ff, "ff"}, {mskstab::control::ControllerKind::Fb, "fb"});
