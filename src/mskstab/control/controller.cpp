#include "mskstab/control/controller.hpp"

#include <algorithm>
#include <cmath>

#include <fmt/ranges.h>

#include "mskstab/error.hpp"

namespace mskstab::control {

const Gains& ControllerOptions::gains_of(ControllerKind k) const {
  switch (k) {
    case ControllerKind::FbFf:
      return fbff;
    case ControllerKind::Ff:
      return ff;
    case ControllerKind::Fb:
      return fb;
  }
  return fbff;
}

void ControllerOptions::validate() const {
  validate_fields(*this);
  schedule.validate(kind, gains(), camera_rate);
}

Controller make_controller(const model::ArmModel& model, const ControllerOptions& o, const Vec2& x_d,
                           model::Branch branch) {
  o.validate();
  Controller c;
  c.kind = o.kind;
  c.x_d = x_d;
  c.theta_d = model::inverse_kinematics(model.arm, x_d, branch, "x_d");
  c.delay = o.delay;
  c.clamp = o.clamp;
  c.tension_max = o.tension_max;
  c.camera_rate = o.camera_rate;
  const Gains& g = o.gains();
  c.schedule = resolve_schedule(o.schedule, g);
  const Mat26 Wd = model::muscle_jacobian(model.muscles, c.theta_d);
  const double cond = model::muscle_jacobian_conditioning(Wd);
  require(cond > 1e-8,
          "Invalid muscles: arrangement \"{}\" has W of rank < 2 at the target theta_d = ({:.6g}, {:.6g}) rad "
          "(singular-value ratio {:.3g}); W must have full row rank: change the muscles (muscles.arrangement or its "
          "geometry) or scenario.x_d.",
          model.muscles.name, c.theta_d[0], c.theta_d[1], cond);
  if (has_feedback(o.kind)) {
    c.kp = g.kp;
    c.kv = g.kv;
  }
  if (has_feedforward(o.kind)) {
    c.v_d = model::internal_force(Wd, g.feedforward_vector());  // (12)
    const std::string field = mskstab::to_string(o.kind) + (g.k_e ? ".k_e" : ".gamma");
    for (int i = 0; i < 6; ++i)
      require_field(c.v_d[i] > 0, field,
                    " gives v_d[{}] = {:.6g} N at the target; the internal force v_d must be > 0 in every muscle "
                    "(v_d = [{:.6g}]).",
                    i + 1, c.v_d[i], fmt::join(c.v_d, ", "));
  }
  return c;
}

model::MuscleVector<double> chain_feedforward_vector(const model::PlanarArm& arm, ControllerKind kind, const Gains& g) {
  const int m = arm.muscle_count();
  if (!has_feedforward(kind)) return model::MuscleVector<double>::Zero(m);
  if (!g.k_e) return model::MuscleVector<double>::Constant(m, g.gamma);  // (13)
  require_field(int(g.k_e->size()) == m, mskstab::to_string(kind) + ".k_e",
                " has {} entries and the arm \"{}\" has {} muscles; give one entry per muscle, or gamma.",
                g.k_e->size(), arm.name, m);
  return Eigen::Map<const Eigen::VectorXd>(g.k_e->data(), m);
}

void require_full_rank(const model::PlanarArm& arm, const model::MuscleJacobianMatrix<double>& W,
                       const model::JointVector<double>& theta) {
  const double cond = model::muscle_jacobian_conditioning(W);
  require(cond > 1e-8,
          "Invalid arm: \"{}\" has W of rank < {} at the target posture theta_d = [{:.6g}] rad (singular-value ratio "
          "{:.3g}); W must have full row rank there: change the muscles or scenario.x_d.",
          arm.name, arm.joints(), fmt::join(theta, ", "), cond);
}

ChainController make_chain_controller(const model::PlanarArm& arm, const ControllerOptions& o, const Vec2& x_d,
                                      const model::JointVector<double>& theta_d) {
  o.validate();
  ChainController c;
  c.kind = o.kind;
  c.x_d = x_d;
  c.theta_d = theta_d;
  c.delay = o.delay;
  c.clamp = o.clamp;
  c.tension_max = o.tension_max;
  c.camera_rate = o.camera_rate;
  const int m = arm.muscle_count();
  c.v_d = model::MuscleVector<double>::Zero(m);
  const model::Frames<double> f = model::frames(arm.chain, theta_d);
  model::MuscleVector<double> q;
  model::MuscleJacobianMatrix<double> Wd;
  model::muscle_lengths(arm.muscles, f, q, Wd);
  require_full_rank(arm, Wd, theta_d);
  const Gains& g = o.gains();
  c.schedule = resolve_schedule(o.schedule, g);
  if (has_feedback(o.kind)) {
    c.kp = g.kp;
    c.kv = g.kv;
  }
  if (has_feedforward(o.kind)) {
    const std::string field = mskstab::to_string(o.kind) + (g.k_e ? ".k_e" : ".gamma");
    c.v_d = model::internal_force(Wd, chain_feedforward_vector(arm, o.kind, g));  // (12)
    if (!g.k_e) c.gamma = g.gamma;
    for (int i = 0; i < m; ++i)
      require_field(c.v_d[i] > 0, field,
                    " gives v_d[{}] = {:.6g} N ({}) at the target; the internal force v_d must be > 0 in every muscle "
                    "(v_d = [{:.6g}]).",
                    i + 1, c.v_d[i], arm.muscle_names[i], fmt::join(c.v_d, ", "));
  }
  return c;
}

namespace {

template <class C>
std::string describe_linearisation(const C& c) {
  const std::vector<int> cut = muscles_clamped_at_target(c);
  if (cut.empty()) return "arm";
  const ClampBounds b = clamp_bounds(c);
  std::vector<int> low, high;  // numbered from 1
  for (int i : cut) (c.v_d[i] <= b.lo ? low : high).push_back(i + 1);
  std::string what;
  if (!low.empty())
    what += fmt::format("v_d_i {} 0 for muscles {}",
                        std::all_of(low.begin(), low.end(), [&](int i) { return c.v_d[i - 1] == 0; }) ? "=" : "<=",
                        fmt::join(low, ", "));
  if (!high.empty())
    what += fmt::format("{}v_d_i >= tension_max = {:g} N for muscles {}", what.empty() ? "" : "; ", b.hi,
                        fmt::join(high, ", "));
  return fmt::format("unclamped arm (the tension clamp is active at the target: {})", what);
}

}  // namespace

std::string linearisation_describes(const Controller& c) { return describe_linearisation(c); }
std::string linearisation_describes(const ChainController& c) { return describe_linearisation(c); }

}  // namespace mskstab::control
