#include "mskstab/simulation/simulator.hpp"

#include <cmath>
#include <limits>

#include "mskstab/error.hpp"
#include "mskstab/internal/dde_solver.hpp"
#include "mskstab/model/internal/trig.hpp"
#include "mskstab/simulation/internal/run.hpp"

namespace mskstab::simulation {

void SimulationOptions::validate(double delay) const {
  validate_fields(*this);
  require_field(delay == 0 || step <= delay, "step", " = {} s; it must not exceed the delay T = {} s.", step, delay);
}

namespace {

// The end point x (1) of a state, by the inline sine of the hot path (model/internal/trig.hpp).
Vec2 end_point_of(const model::ArmParameters& arm, const ArmState& y) {
  return model::end_point(arm, model::internal::trig(Vec2(y[0], y[1])));
}

struct EndPointOf {
  const model::ArmParameters& arm;
  Vec2 operator()(const ArmState& y) const { return end_point_of(arm, y); }
};

}  // namespace

std::optional<double> settling_time(const model::ArmParameters& arm, const History<4>& history, const Vec2& x_d,
                                    double eps) {
  std::vector<double> point, mid;
  return internal::SettlingScan<4, EndPointOf>(EndPointOf{arm}, history, x_d, point, mid)(eps);
}

namespace internal {

DdeOptions prepare_run(const Scenario& s, ClosedLoop& loop, std::vector<double>& frames,
                       std::vector<double>& breakpoints) {
  const control::Controller& c = s.controller;
  loop_breakpoints(c, s.t_final, frames);
  const DdeOptions dde = delayed_run(s.options, s.t_final, c.delay, frames, breakpoints);  // the integrator's part
  if (dde.method == Method::Dopri5) loop.check_feedback_interpolant(dde.abs_tol, dde.rel_tol);
  loop.feedback_needed_until(s.t_final - c.delay);  // the delayed time of the last stage, t_final - T
  return dde;
}

PointRecord record_of(const LoopOutputs& outputs) {
  return {outputs.applied.maxCoeff(), outputs.applied.minCoeff(), outputs.demanded.minCoeff(), outputs.clamped};
}

void point_kinematics(const model::ArmParameters& arm, const History<4>& history, const Vec2& x_d, PointKinematics& k) {
  const auto& p = history.points();
  k.resize(p.size());
  for (std::size_t i = 0; i < p.size(); ++i) {
    const model::Trig tr = model::internal::trig(Vec2(p[i].y[0], p[i].y[1]));
    k.x[i] = model::end_point(arm, tr);
    k.error[i] = (k.x[i] - x_d).norm();
    k.xdot[i] = model::jacobian(arm, tr) * Vec2(p[i].y[2], p[i].y[3]);
  }
}

void measure_outcome(const Scenario& s, const History<4>& history, const std::vector<PointRecord>& aux,
                     PointKinematics& kinematics, Outcome& out, std::vector<double>& mid_error) {
  const Vec2 x_d = s.controller.x_d;
  measure_outcome(
      {s.x0, x_d, s.t_final, s.settle_eps}, [&](const ArmState& y) { return end_point_of(s.model.arm, y); }, history,
      aux, kinematics, out, mid_error);
}

}  // namespace internal

// A run's buffers beside its histories: kept from run to run, so that a warmed-up Simulator
// allocates nothing. Made by the first run, in the thread that runs it: the simulators of a sweep's
// workers are made one after another by one thread, and their workspaces side by side (the vectors'
// ends, written at every stored point) would share cache lines (docs/performance.md, "Design choices").
struct Simulator::Workspace {
  std::vector<internal::PointRecord> aux;
  std::vector<double> breakpoints;
  std::vector<double> frames;
  internal::PointKinematics kinematics;  // outcome measures
  std::vector<double> mid_error;         // settling-time scan
};

Simulator::Simulator() = default;
Simulator::~Simulator() = default;
Simulator::Simulator(const Simulator& other) : history_(other.history_), feedback_history_(other.feedback_history_) {}
Simulator& Simulator::operator=(const Simulator& other) {
  history_ = other.history_;
  feedback_history_ = other.feedback_history_;
  return *this;
}
Simulator::Simulator(Simulator&&) noexcept = default;
Simulator& Simulator::operator=(Simulator&&) noexcept = default;

Outcome Simulator::run(const Scenario& s, const StopToken& stop) {
  if (!work_) work_ = std::make_unique<Workspace>();
  Workspace& w = *work_;
  ClosedLoop loop(s.model, s.controller, history_, feedback_history_);
  const DdeOptions dde = internal::prepare_run(s, loop, w.frames, w.breakpoints);
  w.aux.clear();

  // What the loop applied at every stored point, the left and right copies of a breakpoint where y'
  // jumps (camera frames) included, so that aux[k] belongs to history point k.
  struct RecordingLoop {
    ClosedLoop& loop;
    std::vector<internal::PointRecord>& aux;
    void operator()(const ArmState& y, ArmState& dydt, double t) const { loop(y, dydt, t); }
    void begin_segment(double t) { loop.begin_segment(t); }
    void store_point(double t, const ArmState& y, const ArmState& dydt) {
      loop.store_point(t, y, dydt);
      aux.push_back(internal::record_of(loop.last_outputs()));  // the last evaluation's: at this point
    }
  } system{loop, w.aux};

  Outcome out;
  auto observer = [&](double t, const ArmState& y, const ArmState&) {
    return internal::point_is_sound(t, y, std::span(y).subspan(2), w.aux.size(), s.options.max_joint_speed, out.reason,
                                    stop);
  };
  const ArmState y0{s.theta0[0], s.theta0[1], 0.0, 0.0};
  out.stats = integrate_dde<4>(system, history_, 0.0, y0, w.breakpoints, dde, observer);
  internal::point_kinematics(s.model.arm, history_, s.controller.x_d, w.kinematics);
  internal::measure_outcome(s, history_, w.aux, w.kinematics, out, w.mid_error);
  return out;
}

std::vector<Sample> Simulator::sample(const Scenario& s, double dt) {
  std::vector<Sample> out;
  const auto& p = history_.points();
  if (p.empty()) return out;
  const double t_end = p.back().t;
  ClosedLoop loop(s.model, s.controller, history_, feedback_history_);
  LoopOutputs lo;
  const auto n = static_cast<std::size_t>(std::floor(t_end / dt * (1 + 1e-12)));
  out.reserve(n + 1);
  for (std::size_t k = 0; k <= n; ++k) {
    const double t = static_cast<double>(k) * dt;
    Sample smp;
    smp.t = t;
    if (k == 0)
      smp.y = p.front().y;
    else
      history_.eval(t, smp.y);
    loop.begin_segment(t);
    ArmState dydt;
    loop.evaluate(smp.y, dydt, t, &lo);
    smp.alpha = lo.applied;
    smp.x = end_point_of(s.model.arm, smp.y);
    out.push_back(smp);
  }
  return out;
}

Outcome simulate(const Scenario& scenario, const StopToken& stop) {
  scenario.options.validate(scenario.controller.delay);
  Simulator sim;
  return sim.run(scenario, stop);
}

std::string format_seconds(const std::optional<double>& t, int decimals) {
  return t ? fmt::format("{:.{}f}", *t, decimals) : std::string("not settled");
}

SimulationResult simulate_sampled(const Scenario& scenario, const StopToken& stop) {
  scenario.options.validate(scenario.controller.delay);
  Simulator sim;
  SimulationResult r;
  r.outcome = sim.run(scenario, stop);
  r.trajectory = sim.sample(scenario, scenario.options.sample);
  return r;
}

}  // namespace mskstab::simulation
