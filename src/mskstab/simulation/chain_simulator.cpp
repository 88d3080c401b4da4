#include "mskstab/simulation/chain_simulator.hpp"

#include <algorithm>
#include <cmath>

#include "mskstab/internal/dde_solver.hpp"
#include "mskstab/simulation/internal/chain_loop.hpp"
#include "mskstab/simulation/internal/outcome.hpp"

namespace mskstab::simulation {

using model::JointVector;
using model::MuscleVector;

namespace {

using Joints = internal::JointsOf<double>;
using ChainKinematics = internal::KinematicsOf<double>;
using ChainOutputs = internal::LoopOutputs<double>;

// The feedforward scale of time t without a measured error (no feedback, or the camera's frames: a
// time schedule only).
double feedforward_scale(const control::ChainController& c, double t) {
  return c.schedule ? c.schedule->feedforward_scale(t) : 1.0;
}

// y' from y and the delayed state yd (internal/chain_loop.hpp) with the ideal camera: u_b (16) from
// yd with the gains of the present time (or of the measured error), and the feedforward; yd is unused
// without feedback.
void evaluate_delayed(const ChainScenario& s, double t, const ChainState& y, const ChainState& yd, ChainState& dydt,
                      ChainOutputs& out) {
  const control::ChainController& c = s.controller;
  if (!c.feedback()) return internal::loop_derivative<double>(s.arm, c, feedforward_scale(c, t), y, nullptr, dydt, out);
  const internal::LoopGains<double> g = internal::gains_at(s.arm, c, t, yd);
  const MuscleVector<double> u_b = internal::feedback_of_state(s.arm, c.x_d, g, yd);
  internal::loop_derivative(s.arm, c, g.ff_scale, y, &u_b, dydt, out);
}

// The odeint System of the loop (internal/dde_solver.hpp).
class ChainLoop {
 public:
  ChainLoop(const ChainScenario& s, const History<kChainStateWidth>& history,
            std::vector<internal::PointRecord>& records)
      : s_(s), history_(history), records_(records) {}

  void operator()(const ChainState& y, ChainState& dydt, double t) const { evaluate(y, dydt, t, last_); }
  void evaluate(const ChainState& y, ChainState& dydt, double t, ChainOutputs& out) const {
    const control::ChainController& c = s_.controller;
    if (c.feedback() && c.camera_rate > 0)
      return internal::loop_derivative(s_.arm, c, feedforward_scale(c, t), y, &held_u_b_, dydt, out);
    ChainState yd = y;
    if (c.feedback() && c.delay > 0) history_.eval(t - c.delay, yd);
    evaluate_delayed(s_, t, y, yd, dydt, out);
  }

  // With a camera: the feedback of the newest frame that arrived by t (frame j is taken at
  // s_j = j / f_cam and arrives at s_j + T), its velocity from the frame before.
  void begin_segment(double t) {
    const control::ChainController& c = s_.controller;
    if (!c.feedback() || c.camera_rate <= 0) return;
    const double f = c.camera_rate;
    const double j = std::floor((t - c.delay) * f + 1e-9);
    ChainState now{}, before{};
    history_.eval(j / f, now);
    history_.eval((j - 1) / f, before);
    const int n = s_.arm.joints();
    const ChainKinematics k_now(s_.arm, Joints(now, n).theta);
    const Vec2 x_before = model::end_point(s_.arm.chain, model::frames(s_.arm.chain, Joints(before, n).theta));
    held_u_b_ = internal::feedback_tension(k_now, control::feedback_force(c, k_now.x, Vec2((k_now.x - x_before) * f)));
  }
  void store_point(double, const ChainState&, const ChainState&) {
    records_.push_back({last_.applied.maxCoeff(), last_.applied.minCoeff(), last_.demand.minCoeff(), last_.clamped});
  }

 private:
  const ChainScenario& s_;
  const History<kChainStateWidth>& history_;
  std::vector<internal::PointRecord>& records_;
  MuscleVector<double> held_u_b_;
  mutable ChainOutputs last_;
};

ChainState initial_state(const ChainScenario& s) {
  ChainState y0{};
  for (int i = 0; i < s.arm.joints(); ++i) y0[i] = s.theta0[i];
  return y0;
}

}  // namespace

Vec2 end_point_of(const model::PlanarArm& arm, const ChainState& y) {
  return model::end_point(arm.chain, model::frames(arm.chain, Joints(y, arm.joints()).theta));
}

std::optional<double> settling_time(const model::PlanarArm& arm, const History<kChainStateWidth>& history,
                                    const Vec2& x_d, double eps) {
  std::vector<double> point, mid;
  const auto end_point = [&](const ChainState& y) { return end_point_of(arm, y); };
  return internal::SettlingScan<kChainStateWidth, decltype(end_point)>(end_point, history, x_d, point, mid)(eps);
}

struct ChainSimulator::Workspace {
  std::vector<internal::PointRecord> records;
  std::vector<double> frames, breakpoints, mid_error;
  internal::PointKinematics kinematics;
};

ChainSimulator::ChainSimulator() = default;
ChainSimulator::~ChainSimulator() = default;
ChainSimulator::ChainSimulator(ChainSimulator&&) noexcept = default;
ChainSimulator& ChainSimulator::operator=(ChainSimulator&&) noexcept = default;

Outcome ChainSimulator::run(const ChainScenario& s, const StopToken& stop) {
  if (!work_) work_ = std::make_unique<Workspace>();
  Workspace& w = *work_;
  const control::ChainController& c = s.controller;
  const int n = s.arm.joints();
  internal::loop_breakpoints(c, s.t_final, w.frames);
  const DdeOptions dde = delayed_run(s.options, s.t_final, c.delay, w.frames, w.breakpoints);
  w.records.clear();
  ChainLoop loop(s, history_, w.records);
  Outcome out;
  auto observer = [&](double t, const ChainState& y, const ChainState&) {
    return internal::point_is_sound(t, std::span(y).first(2 * n), std::span(y).subspan(n, n), w.records.size(),
                                    s.options.max_joint_speed, out.reason, stop);
  };
  out.stats = integrate_dde<kChainStateWidth>(loop, history_, 0.0, initial_state(s), w.breakpoints, dde, observer);

  const auto& p = history_.points();
  w.kinematics.resize(p.size());
  for (std::size_t i = 0; i < p.size(); ++i) {
    const Joints j(p[i].y, n);
    const model::Frames<double> f = model::frames(s.arm.chain, j.theta);
    w.kinematics.x[i] = model::end_point(s.arm.chain, f);
    w.kinematics.xdot[i] = model::jacobian(s.arm.chain, f) * j.w;
    w.kinematics.error[i] = (w.kinematics.x[i] - c.x_d).norm();
  }
  internal::measure_outcome(
      {s.x0, c.x_d, s.t_final, s.settle_eps}, [&](const ChainState& y) { return end_point_of(s.arm, y); }, history_,
      w.records, w.kinematics, out, w.mid_error);
  return out;
}

std::vector<ChainSample> ChainSimulator::sample(const ChainScenario& s, double dt) const {
  std::vector<ChainSample> out;
  const auto& p = history_.points();
  if (p.empty()) return out;
  const int n = s.arm.joints();
  std::vector<internal::PointRecord> unused;
  ChainLoop loop(s, history_, unused);
  const auto count = static_cast<std::size_t>(std::floor(p.back().t / dt * (1 + 1e-12)));
  out.reserve(count + 1);
  for (std::size_t k = 0; k <= count; ++k) {
    const double t = static_cast<double>(k) * dt;
    ChainState y;
    if (k == 0)
      y = p.front().y;
    else
      history_.eval(t, y);
    loop.begin_segment(t);
    ChainState dydt;
    ChainOutputs o;
    loop.evaluate(y, dydt, t, o);
    const Joints j(y, n);
    out.push_back({t, end_point_of(s.arm, y), j.theta, j.w, o.applied});
  }
  return out;
}

ChainSimulationResult simulate_chain(const ChainScenario& s, const StopToken& stop) {
  s.options.validate(s.controller.delay);
  ChainSimulator sim;
  ChainSimulationResult r;
  r.outcome = sim.run(s, stop);
  r.trajectory = sim.sample(s, s.options.sample);
  return r;
}

void chain_rhs(const ChainScenario& s, const ChainState& y, const ChainState& y_delayed, ChainState& dydt,
               MuscleVector<double>& applied, double t) {
  ChainOutputs o;
  evaluate_delayed(s, t, y, y_delayed, dydt, o);
  applied = o.applied;
}

}  // namespace mskstab::simulation
