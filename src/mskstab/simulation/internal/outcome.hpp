#pragma once
// The outcome measures of a run (docs/model.md, "Outcome measures") and the checks of its points, for any
// arm: the paper's (Simulator, BatchSimulator, state (theta, thetadot) of 4) and any planar chain
// (ChainSimulator, a state of 2 kMaxJoints), each passing its end point x(y) (1).
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "mskstab/error.hpp"
#include "mskstab/internal/golden_section.hpp"
#include "mskstab/simulation/history.hpp"
#include "mskstab/simulation/simulator.hpp"
#include "mskstab/stop.hpp"

namespace mskstab::simulation::internal {

// What the loop applied at one stored point (the outcome measures' tensions and clamp time).
struct PointRecord {
  double alpha_max, alpha_min, demand_min;
  bool clamped;
};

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

// The reaching task the measures refer to.
struct Task {
  Vec2 x0, x_d;  // start and target end points [m]
  double t_final, settle_eps;
};

// The breakpoints a camera adds to a run: frames arrive at j / f_cam + T, where the held feedback
// changes (none for camera_rate = 0, the ideal camera).
inline void camera_frames(double camera_rate, double delay, double t_final, std::vector<double>& out) {
  out.clear();
  if (camera_rate > 0)
    for (int j = 0;; ++j) {
      const double b = j / camera_rate + delay;
      if (b >= t_final) break;
      out.push_back(b);
    }
}
// The breakpoints the loop of controller c (Controller or ChainController) adds to a run: its
// camera's frames and its time schedule's knots, where the gains' slopes change (the error blend is
// smooth in the state and adds none).
template <class C>
void loop_breakpoints(const C& c, double t_final, std::vector<double>& out) {
  camera_frames(c.feedback() ? c.camera_rate : 0.0, c.delay, t_final, out);
  if (c.schedule && !c.schedule->by_error()) out.insert(out.end(), c.schedule->t.begin(), c.schedule->t.end());
}

// The observer's test of each stored point (the `stored`-th): a finite state y and joint speeds
// within the bound; `reason` says why not. Polls `stop` every 4096 points.
inline bool point_is_sound(double t, std::span<const double> y, std::span<const double> speeds, std::size_t stored,
                           double max_speed, std::string& reason, const StopToken& stop) {
  if ((stored & 4095) == 4095) stop.throw_if_stopped();  // a long run stays interruptible
  for (double v : y)
    if (!std::isfinite(v)) {
      reason = fmt::format("non-finite state at t = {:.6g} s", t);
      return false;
    }
  double fastest = 0;
  for (double v : speeds) fastest = std::max(fastest, std::abs(v));
  if (fastest > max_speed) {
    reason = fmt::format("joint speed {:.4g} rad/s exceeds solver.max_joint_speed = {} rad/s at t = {:.6g} s", fastest,
                         max_speed, t);
    return false;
  }
  return true;
}

// The settling times of several bands over one history, sharing the errors at the stored points
// and at the interval midpoints (computed when first needed).
template <std::size_t N, class EndPoint>
class SettlingScan {
 public:
  // `point` and `mid` are the caller's buffers for the errors (reused: no allocation once warm);
  // `point` may hold the errors at the stored points already (points_known).
  SettlingScan(const EndPoint& end_point, const History<N>& history, const Vec2& x_d, std::vector<double>& point,
               std::vector<double>& mid, bool points_known = false)
      : end_point_(end_point), p_(history.points()), t0_(history.t0()), x_d_(x_d), point_(point), mid_(mid) {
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
    State<N> y;
    History<N>::hermite(p_[k], p_[k + 1], t, y);
    return (end_point_(y) - x_d_).norm();
  }
  double point(std::size_t k) {
    if (point_[k] == kUnknown) point_[k] = (end_point_(p_[k].y) - x_d_).norm();
    return point_[k];
  }
  double mid(std::size_t k) {
    if (mid_[k] == kUnknown) mid_[k] = error(k, 0.5 * (p_[k].t + p_[k + 1].t));
    return mid_[k];
  }

  EndPoint end_point_;
  const std::vector<HistoryPoint<N>>& p_;
  double t0_;
  Vec2 x_d_;
  std::vector<double>& point_;
  std::vector<double>& mid_;
};

// The outcome measures of a finished run (out.stats and out.reason set) from its history, the
// record of each of its points and their kinematics; mid_error is a workspace.
template <std::size_t N, class EndPoint>
void measure_outcome(const Task& s, const EndPoint& end_point, const History<N>& history,
                     const std::vector<PointRecord>& aux, PointKinematics& kinematics, Outcome& out,
                     std::vector<double>& mid_error) {
  out.t_end = out.stats.t_end;
  const auto& p = history.points();
  const Vec2 x_d = s.x_d;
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
      State<N> y;
      history.eval(t, y);
      return (end_point(y) - x_d).dot(dir);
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
  SettlingScan<N, EndPoint> settling(end_point, history, x_d, kinematics.error, mid_error, true);
  out.settling_time_1mm = settling(1e-3);
  out.settling_time_5mm = settling(5e-3);
  out.settling_time = s.settle_eps == 1e-3   ? out.settling_time_1mm
                      : s.settle_eps == 5e-3 ? out.settling_time_5mm
                                             : settling(s.settle_eps);
  out.status = out.settling_time ? Status::Settled : Status::NotSettled;
  if (out.settling_time) {
    State<N> y;
    history.eval(*out.settling_time, y);
    out.settling_offset = end_point(y) - x_d;
  }
}

}  // namespace mskstab::simulation::internal
