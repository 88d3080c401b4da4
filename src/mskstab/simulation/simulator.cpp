#include "mskstab/simulation/simulator.hpp"

#include <cmath>
#include <limits>

#include "mskstab/error.hpp"
#include "mskstab/internal/dde_solver.hpp"
#include "mskstab/internal/golden_section.hpp"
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

double error_at(const model::ArmParameters& arm, const ArmState& y, const Vec2& x_d) {
  return (end_point_of(arm, y) - x_d).norm();
}

}  // namespace

namespace {

// The settling times of several bands over one history, sharing the errors at the stored points
// and at the interval midpoints (computed when first needed).
class SettlingScan {
 public:
  // `point` and `mid` are the caller's buffers for the errors (reused: no allocation once warm);
  // `point` may hold the errors at the stored points already (points_known).
  SettlingScan(const model::ArmParameters& arm, const History<4>& history, const Vec2& x_d, std::vector<double>& point,
               std::vector<double>& mid, bool points_known = false)
      : arm_(arm), p_(history.points()), t0_(history.t0()), x_d_(x_d), point_(point), mid_(mid) {
    if (!points_known) point_.assign(p_.size(), kUnknown);
    MSKSTAB_DEMAND(point_.size() == p_.size());
    mid_.assign(p_.size(), kUnknown);
  }

  // t_s(eps): scans back for the last interval holding a point outside the band (its start or its
  // midpoint), then locates the exit in it by the Illinois variant of false position, bracketing
  // err(lo) > eps >= err(hi) down to 1e-15 relative.
  std::optional<double> operator()(double eps) {
    const std::size_t n = p_.size();
    if (n == 0 || point(n - 1) > eps) return std::nullopt;
    for (std::size_t k = n - 1; k-- > 0;) {
      if (p_[k + 1].t == p_[k].t) continue;  // a breakpoint stored twice
      const double t_mid = 0.5 * (p_[k].t + p_[k + 1].t);
      const bool mid_out = mid(k) > eps;
      if (!mid_out && !(point(k) > eps)) continue;
      double lo = mid_out ? t_mid : p_[k].t, hi = mid_out ? p_[k + 1].t : t_mid;
      double f_lo = (mid_out ? mid(k) : point(k)) - eps, f_hi = (mid_out ? point(k + 1) : mid(k)) - eps;
      int side = 0;  // the end kept on the last two iterations (Illinois: halve its value)
      for (int it = 0; it < 100 && hi - lo > 1e-15 * std::max(1.0, hi); ++it) {
        double m = (f_hi == f_lo) ? 0.5 * (lo + hi) : hi - f_hi * (hi - lo) / (f_hi - f_lo);
        if (!(m > lo && m < hi)) m = 0.5 * (lo + hi);
        const double f_m = error(k, m) - eps;
        if (f_m > 0) {
          lo = m, f_lo = f_m;
          if (side == -1) f_hi *= 0.5;
          side = -1;
        } else {
          hi = m, f_hi = f_m;
          if (side == 1) f_lo *= 0.5;
          side = 1;
        }
      }
      return hi;
    }
    return t0_;
  }

 private:
  static constexpr double kUnknown = -1.0;
  double error(std::size_t k, double t) const {
    ArmState y;
    History<4>::hermite(p_[k], p_[k + 1], t, y);
    return error_at(arm_, y, x_d_);
  }
  double point(std::size_t k) {
    if (point_[k] == kUnknown) point_[k] = error_at(arm_, p_[k].y, x_d_);
    return point_[k];
  }
  double mid(std::size_t k) {
    if (mid_[k] == kUnknown) mid_[k] = error(k, 0.5 * (p_[k].t + p_[k + 1].t));
    return mid_[k];
  }

  const model::ArmParameters& arm_;
  const std::vector<HistoryPoint<4>>& p_;
  double t0_;
  Vec2 x_d_;
  std::vector<double>& point_;
  std::vector<double>& mid_;
};

}  // namespace

std::optional<double> settling_time(const model::ArmParameters& arm, const History<4>& history, const Vec2& x_d,
                                    double eps) {
  std::vector<double> point, mid;
  return SettlingScan(arm, history, x_d, point, mid)(eps);
}

namespace internal {

DdeOptions prepare_run(const Scenario& s, ClosedLoop& loop, std::vector<double>& frames,
                       std::vector<double>& breakpoints) {
  const control::Controller& c = s.controller;
  // Camera frames arrive at j / f_cam + T: the held feedback changes there.
  frames.clear();
  if (c.feedback() && c.camera_rate > 0)
    for (int j = 0;; ++j) {
      const double b = j / c.camera_rate + c.delay;
      if (b >= s.t_final) break;
      frames.push_back(b);
    }
  DdeOptions dde = static_cast<const DdeOptions&>(s.options);  // the integrator's part
  if (c.delay > 0) dde.max_step = c.delay;
  if (dde.method == Method::Dopri5) loop.check_feedback_interpolant(dde.abs_tol, dde.rel_tol);
  loop.feedback_needed_until(s.t_final - c.delay);  // the delayed time of the last stage, t_final - T
  make_breakpoints(0.0, s.t_final, c.delay, frames, breakpoints,
                   dde.method == Method::Dopri5 ? kDopri5Multiples : std::numeric_limits<int>::max());
  return dde;
}

bool point_is_sound(double t, const ArmState& y, std::size_t stored, double max_speed, std::string& reason,
                    const StopToken& stop) {
  if ((stored & 4095) == 4095) stop.throw_if_stopped();  // a long run stays interruptible
  for (double v : y)
    if (!std::isfinite(v)) {
      reason = fmt::format("non-finite state at t = {:.6g} s", t);
      return false;
    }
  if (std::abs(y[2]) > max_speed || std::abs(y[3]) > max_speed) {
    reason = fmt::format("joint speed {:.4g} rad/s exceeds solver.max_joint_speed = {} rad/s at t = {:.6g} s",
                         std::max(std::abs(y[2]), std::abs(y[3])), max_speed, t);
    return false;
  }
  return true;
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
  out.t_end = out.stats.t_end;
  const auto& p = history.points();
  const Vec2 x_d = s.controller.x_d;
  const Vec2 dir = (x_d - s.x0).norm() > 0 ? Vec2((x_d - s.x0).normalized()) : Vec2::Zero();
  out.peak_tension = -std::numeric_limits<double>::infinity();
  out.min_tension = out.min_demanded_tension = std::numeric_limits<double>::infinity();
  double clamped_time = 0;
  Vec2 x_prev = s.x0;
  std::size_t k_over = 0;  // the stored point furthest past the target
  const std::size_t m = p.size();
  Vec2 xdot_prev = Vec2::Zero();
  MSKSTAB_DEMAND(kinematics.error.size() == m);
  const std::vector<double>& point_error = kinematics.error;  // |x - x_d| at each point
  for (std::size_t k = 0; k < m; ++k) {
    const Vec2& x = kinematics.x[k];
    const Vec2& xdot = kinematics.xdot[k];
    out.peak_tension = std::max(out.peak_tension, aux[k].alpha_max);
    out.min_tension = std::min(out.min_tension, aux[k].alpha_min);
    out.min_demanded_tension = std::min(out.min_demanded_tension, aux[k].demand_min);
    if (aux[k].clamped && k + 1 < m) clamped_time += p[k + 1].t - p[k].t;
    if ((x - x_d).dot(dir) > out.overshoot) {
      out.overshoot = (x - x_d).dot(dir);
      k_over = k;
    }
    if (k > 0 && p[k].t > p[k - 1].t) {
      // Simpson's rule for the integral of |xdot| over the step, with the midpoint velocity of the
      // cubic Hermite through (x, xdot) at both ends: O(h^4), where chords are O(h^2).
      const double h = p[k].t - p[k - 1].t;
      const Vec2 v_mid = 1.5 * (x - x_prev) / h - 0.25 * (xdot_prev + xdot);
      const double step_length = h / 6 * (xdot_prev.norm() + 4 * v_mid.norm() + xdot.norm());
      out.path_length += step_length;
      if (p[k - 1].t >= out.t_end - 0.5) out.path_last_half_second += step_length;
    }
    if (p[k].t >= out.t_end - 0.5)
      out.max_error_last_half_second = std::max(out.max_error_last_half_second, point_error[k]);
    x_prev = x;
    xdot_prev = xdot;
  }
  out.clamp_active_fraction = clamped_time / s.t_final;
  if (out.overshoot > 0 && m >= 2) {
    // The furthest point lies between the stored neighbours of k_over: locate it on the dense
    // (Hermite) solution by golden-section search.
    const double a = p[k_over == 0 ? 0 : k_over - 1].t, b = p[std::min(k_over + 1, m - 1)].t;
    auto past = [&](double t) {
      ArmState y;
      history.eval(t, y);
      return (end_point_of(s.model.arm, y) - x_d).dot(dir);
    };
    const LineMinimum m = golden_section_minimize([&](double t) { return -past(t); }, a, b, 1e-12);
    out.overshoot = std::max(out.overshoot, -m.f);
  }

  if (out.stats.stop != DdeStop::Completed) {
    out.status = Status::Diverged;
    if (out.reason.empty())
      out.reason = out.stats.stop == DdeStop::StepTooSmall ? "step size fell below min_step" : "max_steps reached";
    out.final_error = std::isfinite(p.back().y[0]) ? point_error.back() : std::numeric_limits<double>::infinity();
    return;
  }
  out.final_error = point_error.back();
  out.final_offset = kinematics.x.back() - x_d;
  SettlingScan settling(s.model.arm, history, x_d, kinematics.error, mid_error, true);
  out.settling_time_1mm = settling(1e-3);
  out.settling_time_5mm = settling(5e-3);
  out.settling_time = s.settle_eps == 1e-3   ? out.settling_time_1mm
                      : s.settle_eps == 5e-3 ? out.settling_time_5mm
                                             : settling(s.settle_eps);
  out.status = out.settling_time ? Status::Settled : Status::NotSettled;
  if (out.settling_time) {
    ArmState y;
    history.eval(*out.settling_time, y);
    out.settling_offset = end_point_of(s.model.arm, y) - x_d;
  }
}

}  // namespace internal

// A run's buffers beside its histories: kept from run to run, so that a warmed-up Simulator
// allocates nothing. Made by the first run, in the thread that runs it: the simulators of a sweep's
// workers are made one after another by one thread, and their workspaces side by side (the vectors'
// ends, written at every stored point) made the refined 5 mm map 19 % slower on 2 threads.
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
    return internal::point_is_sound(t, y, w.aux.size(), s.options.max_joint_speed, out.reason, stop);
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
