#include "mskstab/control/feedback_formulas.hpp"

#include <gtest/gtest.h>

#include <Eigen/Core>
#include <bit>
#include <cmath>
#include <cstdint>
#include <unsupported/Eigen/AutoDiff>

#include "mskstab/control/controller.hpp"
#include "mskstab/model/arm_model.hpp"

// The one source of the two-link feedback law (control/feedback_formulas.hpp, on
// model/two_link_formulas.hpp) instantiated for the number types it is written for: Eigen's
// AutoDiffScalar (exact derivatives, against the analytic rates and against central differences)
// and packed doubles (the batch simulator's lanes, bitwise against double).
namespace mskstab::control {
namespace {

namespace mf = model::formulas;
namespace cf = control::formulas;
using AD = Eigen::AutoDiffScalar<Eigen::VectorXd>;

const model::ArmModel kModel = model::paper_model();

// A variable: value x, derivative 1 in slot i of n.
AD variable(double x, int n, int i) { return AD(x, n, i); }
AD constant(double x, int n) { return AD(x, Eigen::VectorXd::Zero(n)); }

// The split of u_b (16) at theta with thetadot = w, gains and target, in any number type D.
template <class D>
struct Split {
  D value[18], rate[18], W[2][6], Wd[2][6];
};
template <class D>
Split<D> split_at(const D (&theta)[2], const D (&w)[2], const D (&kp)[2], const D (&kv)[2], const D (&x_d)[2]) {
  using std::cos, std::sin;
  const mf::AngleTrig<D> t(sin(theta[0]), cos(theta[0]), sin(theta[1]), cos(theta[1]));
  Split<D> s;
  D J[2][2], Jd[2][2], x[2];
  mf::jacobian(kModel.arm.L1, kModel.arm.L2, t, J);
  mf::jacobian_rate(kModel.arm.L1, kModel.arm.L2, t, w[0], w[1], Jd);
  mf::end_point(kModel.arm.L1, kModel.arm.L2, t, x);
  mf::packed_muscle_jacobian(kModel.muscles.packed(), t, w[0], w[1], s.W, s.Wd);
  const D e[2] = {x[0] - x_d[0], x[1] - x_d[1]};
  const D xdot[2] = {J[0][0] * w[0] + J[0][1] * w[1], J[1][0] * w[0] + J[1][1] * w[1]};
  cf::feedback_split(s.W, s.Wd, J, Jd, e, xdot, kp, kv, s.value, s.rate);
  return s;
}

// Differentiated exactly in theta, a and B have the rates of the analytic formula along w, and W
// has dW/dt: (dvalue/dtheta) w = rate.
TEST(FeedbackFormulas, ExactDerivativesInThetaAreTheAnalyticRates) {
  const double th[2] = {0.5, 1.4}, wv[2] = {0.9, -1.3};
  const AD theta[2] = {variable(th[0], 2, 0), variable(th[1], 2, 1)};
  const AD w[2] = {constant(wv[0], 2), constant(wv[1], 2)};
  const AD kp[2] = {constant(12, 2), constant(20, 2)}, kv[2] = {constant(2.5, 2), constant(4, 2)};
  const AD x_d[2] = {constant(-0.2, 2), constant(0.25, 2)};
  const Split<AD> s = split_at(theta, w, kp, kv, x_d);
  const Eigen::Vector2d wvec(wv[0], wv[1]);
  double worst = 0;
  for (int k = 0; k < 18; ++k) {
    const double along = s.value[k].derivatives().dot(wvec);
    worst = std::max(worst, std::abs(along - s.rate[k].value()) / (1 + std::abs(along)));
  }
  EXPECT_LT(worst, 1e-12) << "a, B rates";
  worst = 0;
  for (int r = 0; r < 2; ++r)
    for (int i = 0; i < 6; ++i) {
      const double along = s.W[r][i].derivatives().dot(wvec);
      worst = std::max(worst, std::abs(along - s.Wd[r][i].value()) / (1 + std::abs(along)));
    }
  EXPECT_LT(worst, 1e-13) << "dW/dt";
}

// u_b (16) of a state, differentiated exactly in the gains and the target (the later scheduling
// issue's parameters) against central differences of the double instantiation.
TEST(FeedbackFormulas, ExactGradientOfTheFeedbackTensionMatchesCentralDifferences) {
  const double p0[6] = {12, 20, 2.5, 4, -0.2, 0.25};  // kp, kv, x_d
  const double th[2] = {0.45, 1.5}, wv[2] = {0.7, -0.4};
  auto tension = []<class D>(const D(&p)[6], const D(&theta)[2], const D(&w)[2], D(&ub)[6]) {
    using std::cos, std::sin;
    const mf::AngleTrig<D> t(sin(theta[0]), cos(theta[0]), sin(theta[1]), cos(theta[1]));
    D J[2][2], x[2], W[2][6], f[2];
    mf::jacobian(kModel.arm.L1, kModel.arm.L2, t, J);
    mf::end_point(kModel.arm.L1, kModel.arm.L2, t, x);
    mf::packed_muscle_jacobian(kModel.muscles.packed(), t, w[0], w[1], W);
    const D xdot[2] = {J[0][0] * w[0] + J[0][1] * w[1], J[1][0] * w[0] + J[1][1] * w[1]};
    const D kp[2] = {p[0], p[1]}, kv[2] = {p[2], p[3]}, x_d[2] = {p[4], p[5]};
    cf::feedback_force(kp, kv, x_d, x, xdot, f);
    cf::feedback_tension(W, J, f, ub);
  };
  AD p[6], ub[6];
  for (int j = 0; j < 6; ++j) p[j] = variable(p0[j], 6, j);
  const AD theta[2] = {constant(th[0], 6), constant(th[1], 6)}, w[2] = {constant(wv[0], 6), constant(wv[1], 6)};
  tension(p, theta, w, ub);
  double worst = 0;
  for (int j = 0; j < 6; ++j) {
    const double h = 1e-6;
    double pp[6], pn[6], up[6], un[6];
    std::copy(p0, p0 + 6, pp), std::copy(p0, p0 + 6, pn);
    pp[j] += h, pn[j] -= h;
    tension(pp, th, wv, up);
    tension(pn, th, wv, un);
    for (int i = 0; i < 6; ++i) {
      const double fd = (up[i] - un[i]) / (2 * h);
      worst = std::max(worst, std::abs(ub[i].derivatives()[j] - fd) / (1 + std::abs(fd)));
    }
  }
  EXPECT_LT(worst, 1e-8);
  // And the Eigen face (Controller's feedback_tension) gives the double instantiation's numbers.
  double u[6];
  tension(p0, th, wv, u);
  const model::Trig tr(Vec2(th[0], th[1]));
  Controller c;
  c.kp = Vec2(p0[0], p0[1]), c.kv = Vec2(p0[2], p0[3]), c.x_d = Vec2(p0[4], p0[5]);
  const Mat2 J = model::jacobian(kModel.arm, tr);
  const Vec6 face = feedback_tension(model::muscle_jacobian(kModel.muscles, tr), J,
                                     feedback_force(c, model::end_point(kModel.arm, tr), J * Vec2(wv[0], wv[1])));
  for (int i = 0; i < 6; ++i) EXPECT_NEAR(face[i], u[i], 1e-12 * (1 + std::abs(u[i])));  // sin, cos differ
}

// Four runs in the lanes of a GCC vector: each lane is bitwise the double instantiation at its own
// inputs, the clamp included (NaN passes; -inf, +inf bounds leave every value).
TEST(FeedbackFormulas, LanesAreBitwiseTheDoubleInstantiation) {
  using V4 = double __attribute__((vector_size(32)));
  const double th0[4] = {0.5, 0.2, 1.1, -0.3}, th1[4] = {1.4, 2.0, 0.7, 1.9}, w0[4] = {0.9, -2, 0, 5},
               w1[4] = {-1.3, 0.4, 3, -0.1}, kp0[4] = {12, 80, 1, 0}, kv1[4] = {2.5, 10, 0.1, 7};
  auto vec = [](const double(&a)[4]) { return V4{a[0], a[1], a[2], a[3]}; };
  auto instantiation = []<class D>(const D& t0, const D& t1, const D& a, const D& b, const D& g0, const D& g1) {
    const D theta[2] = {t0, t1}, w[2] = {a, b}, kp[2] = {g0, g0 + g1}, kv[2] = {g1, 0.5 * g1};
    const D x_d[2] = {t0 * 0 - 0.2, t0 * 0 + 0.25};
    return split_at(theta, w, kp, kv, x_d);
  };
  // The formulas start from given sines and cosines: the C library's, lane by lane, as split_at's.
  const Split<V4> lanes = [&] {
    Split<V4> s;
    V4 s1, c1, s2, c2;
    for (int l = 0; l < 4; ++l)
      s1[l] = std::sin(th0[l]), c1[l] = std::cos(th0[l]), s2[l] = std::sin(th1[l]), c2[l] = std::cos(th1[l]);
    const mf::AngleTrig<V4> t(s1, c1, s2, c2);
    const V4 L1 = V4{} + kModel.arm.L1, L2 = V4{} + kModel.arm.L2;
    V4 J[2][2], Jd[2][2], x[2];
    const V4 wa = vec(w0), wb = vec(w1), g0 = vec(kp0), g1 = vec(kv1);
    mf::jacobian(L1, L2, t, J);
    mf::jacobian_rate(L1, L2, t, wa, wb, Jd);
    mf::end_point(L1, L2, t, x);
    mf::packed_muscle_jacobian(kModel.muscles.packed(), t, wa, wb, s.W, s.Wd);
    const V4 x_d[2] = {vec(th0) * 0 - 0.2, vec(th0) * 0 + 0.25};
    const V4 e[2] = {x[0] - x_d[0], x[1] - x_d[1]};
    const V4 xdot[2] = {J[0][0] * wa + J[0][1] * wb, J[1][0] * wa + J[1][1] * wb};
    const V4 kp[2] = {g0, g0 + g1}, kv[2] = {g1, 0.5 * g1};
    cf::feedback_split(s.W, s.Wd, J, Jd, e, xdot, kp, kv, s.value, s.rate);
    return s;
  }();
  for (int l = 0; l < 4; ++l) {
    const Split<double> one = instantiation(th0[l], th1[l], w0[l], w1[l], kp0[l], kv1[l]);
    for (int k = 0; k < 18; ++k) {
      EXPECT_EQ(std::bit_cast<std::uint64_t>(one.value[k]), std::bit_cast<std::uint64_t>(lanes.value[k][l]));
      EXPECT_EQ(std::bit_cast<std::uint64_t>(one.rate[k]), std::bit_cast<std::uint64_t>(lanes.rate[k][l]));
    }
  }
  constexpr double inf = std::numeric_limits<double>::infinity();
  const V4 a{-1, 50, NAN, 150}, lo{0, 0, 0, -inf}, hi{100, 100, 100, inf};
  const V4 c = cf::clamp(a, lo, hi);
  for (int l = 0; l < 4; ++l)
    EXPECT_EQ(std::bit_cast<std::uint64_t>(c[l]), std::bit_cast<std::uint64_t>(cf::clamp(a[l], lo[l], hi[l])));
  EXPECT_EQ(c[0], 0.0);
  EXPECT_EQ(c[1], 50.0);
  EXPECT_TRUE(std::isnan(c[2]));
  EXPECT_EQ(c[3], 150.0);
}

}  // namespace
}  // namespace mskstab::control
