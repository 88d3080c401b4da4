#include "mskstab/stability/clamped_target.hpp"

#include <cmath>
#include <complex>
#include <numbers>

#include <Eigen/LU>

#include "mskstab/internal/golden_section.hpp"
#include "mskstab/model/arm.hpp"
#include "mskstab/model/muscles.hpp"

namespace mskstab::stability {

namespace {

using Mat2c = Eigen::Matrix<Complex, 2, 2>;

// |phi(f)| for the unit vector f at angle a.
double phi_norm(const Mat26& W, const Mat62& Jhat, const std::vector<int>& clamped, double a) {
  const Vec6 u = Jhat * Vec2(std::cos(a), std::sin(a));
  Vec2 phi = Vec2::Zero();
  for (int i : clamped) phi += 0.5 * std::abs(u[i]) * W.col(i);
  return phi.norm();
}

// sigma_max of G(i w).
double loop_gain(const LinearDelaySystem& s, const Mat2& J, const Vec2& kp, const Vec2& kv, double w) {
  const Complex iw(0, w), z = std::exp(-iw * s.T);
  const Mat2c Delta = (iw * iw) * s.M.cast<Complex>() + iw * s.D.cast<Complex>() + s.K.cast<Complex>() +
                      z * (iw * s.Bv.cast<Complex>() + s.Bp.cast<Complex>());
  const Mat2c C = z * (kp.cast<Complex>().asDiagonal() * J.cast<Complex>() +
                       iw * (kv.cast<Complex>().asDiagonal() * J.cast<Complex>()));
  const Mat2c G = C * Delta.inverse();
  // sigma_max^2 is the larger eigenvalue of the Hermitian G* G: (tr + sqrt(tr^2 - 4 det)) / 2, det = |det G|^2.
  const double tr = G.squaredNorm(), det = std::norm(G.determinant());
  return std::sqrt(0.5 * (tr + std::sqrt(std::max(0.0, tr * tr - 4 * det))));
}

}  // namespace

double clamp_sector_gain(const Mat26& W, const Mat62& Jhat, const std::vector<int>& clamped) {
  constexpr int kScan = 7200;
  const double step = 2 * std::numbers::pi / kScan;
  double best = 0, at = 0;
  for (int k = 0; k < kScan; ++k)
    if (const double v = phi_norm(W, Jhat, clamped, k * step); v > best) best = v, at = k * step;
  const LineMinimum m =
      golden_section_minimize([&](double a) { return -phi_norm(W, Jhat, clamped, a); }, at - step, at + step, 1e-12);
  return std::max(best, -m.f);
}

double clamp_loop_hinf(const LinearDelaySystem& s, const Mat2& J, const Vec2& kp, const Vec2& kv) {
  // A logarithmic grid over [1e-3, 1e4] rad/s (G falls as 1 / w above the arm's modes), then the
  // largest sample refined between its neighbours.
  constexpr int kScan = 2000;
  const double lo = std::log(1e-3), hi = std::log(1e4), step = (hi - lo) / kScan;
  double best = loop_gain(s, J, kp, kv, 0.0), at = lo;
  for (int k = 0; k <= kScan; ++k)
    if (const double v = loop_gain(s, J, kp, kv, std::exp(lo + k * step)); v > best) best = v, at = lo + k * step;
  const LineMinimum m = golden_section_minimize([&](double u) { return -loop_gain(s, J, kp, kv, std::exp(u)); },
                                                at - step, at + step, 1e-12);
  return std::max(best, -m.f);
}

namespace {

// Everything but the delay scans; J is the end point's Jacobian at the target.
ClampedTarget analyse(const model::ArmModel& model, const control::Controller& c, const RootOptions& roots, Mat2& J) {
  ClampedTarget r;
  if (!c.feedback()) return r;
  const control::ClampBounds b = control::clamp_bounds(c);
  std::vector<int> Z;  // the muscles cut at zero tension
  for (int i : control::muscles_clamped_at_target(c)) {
    if (c.v_d[i] <= b.lo) Z.push_back(i);
    r.at_upper_end = r.at_upper_end || c.v_d[i] >= b.hi;
  }
  if (Z.empty() || r.at_upper_end) return r;
  r.clamp_acts = true;
  for (int i : Z) r.clamped_muscles.push_back(i + 1);
  const model::Trig tr(c.theta_d);
  J = model::jacobian(model.arm, tr);
  const Mat26 W = model::muscle_jacobian(model.muscles, tr);
  const Mat62 Jhat = model::jhat(W, J);
  Mat26 WZ = Mat26::Zero();
  for (int i : Z) WZ.col(i) = W.col(i);
  const Mat2 L = J.transpose() - 0.5 * WZ * Jhat;  // tau = -L f + phi(f)
  r.mean_gain = linearize(model, c);
  r.mean_gain.Bv = L * c.kv.asDiagonal() * J;
  r.mean_gain.Bp = L * c.kp.asDiagonal() * J;
  r.roots = characteristic_roots(r.mean_gain, roots);
  r.sector_gain = clamp_sector_gain(W, Jhat, Z);
  r.hinf_norm = r.roots.stable() ? clamp_loop_hinf(r.mean_gain, J, c.kp, c.kv) : std::nan("");
  r.small_gain = r.roots.stable() && r.sector_gain * r.hinf_norm < 1;
  return r;
}

}  // namespace

ClampedTarget clamped_target_at_delay(const model::ArmModel& model, const control::Controller& c,
                                      const RootOptions& roots) {
  Mat2 J;
  return analyse(model, c, roots, J);
}

ClampedTarget clamped_target(const model::ArmModel& model, const control::Controller& c, const RootOptions& roots,
                             double t_max) {
  Mat2 J;
  ClampedTarget r = analyse(model, c, roots, J);
  if (!r.clamp_acts) return r;
  r.margins = delay_margins(r.mean_gain, t_max, roots);
  const auto passes = [&](double T) {
    LinearDelaySystem s = r.mean_gain;
    s.T = T;
    return r.sector_gain * clamp_loop_hinf(s, J, c.kp, c.kv) < 1;
  };
  // The scan stops at the mean-gain margin: beyond it the loop is not stable and G has no H-inf norm.
  r.scan_step = 0.005;
  if (!r.margins.stable_at_zero) return r;
  const double end = std::min(t_max, r.margins.delay_margin.value_or(t_max));
  for (int k = 0; k * r.scan_step < end; ++k) {
    if (!passes(k * r.scan_step)) break;
    r.small_gain_delay = k * r.scan_step;
  }
  return r;
}

}  // namespace mskstab::stability
