#include "mskstab/model/chain.hpp"

#include <cstdio>
#include <random>

#include <Eigen/Cholesky>
#include <unsupported/Eigen/AutoDiff>

#include "helpers.hpp"
#include "mskstab/model/arm.hpp"
#include "mskstab/model/muscles.hpp"

namespace mskstab::model {
namespace {

using test::MatricesNear;

Chain paper_chain(const ArmParameters& a = {}) { return chain_of(a); }
std::vector<MusclePath> paper_paths(const ArmParameters& a = {}) { return muscle_paths_of(default_arrangement(a)); }

VecX<double> vec(const Vec2& v) { return VecX<double>(v); }

// A seeded random chain of n links, with m muscles of up to three via points each, every point
// within 3 cm of its link's axis.
struct RandomArm {
  Chain chain;
  std::vector<MusclePath> muscles;
};
RandomArm random_arm(int n, int m, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> len(0.15, 0.4), mass(0.3, 2.0), side(-0.03, 0.03), unit(0, 1);
  RandomArm r;
  for (int i = 0; i < n; ++i) {
    const double L = len(rng), mi = mass(rng);
    r.chain.links.push_back({L, mi, Vec2(L * unit(rng), side(rng)), mi * L * L / 12 * (0.5 + unit(rng)), unit(rng)});
  }
  const auto point_on = [&](int body) {
    const double along = body == 0 ? -0.05 + 0.1 * unit(rng) : r.chain.links[body - 1].length * unit(rng);
    return BodyPoint{body, Vec2(along, side(rng) + (side(rng) > 0 ? 0.02 : -0.02))};
  };
  for (int k = 0; k < m; ++k) {
    const int origin = std::uniform_int_distribution<int>(0, n - 1)(rng);
    const int insertion = std::uniform_int_distribution<int>(origin + 1, n)(rng);
    const int vias = std::uniform_int_distribution<int>(0, 3)(rng);
    MusclePath p;
    p.points.push_back(point_on(origin));
    std::vector<int> bodies;
    for (int v = 0; v < vias; ++v) bodies.push_back(std::uniform_int_distribution<int>(origin, insertion)(rng));
    std::sort(bodies.begin(), bodies.end());
    for (int b : bodies) p.points.push_back(point_on(b));
    p.points.push_back(point_on(insertion));
    r.muscles.push_back(p);
  }
  return r;
}

VecX<double> random_angles(int n, std::mt19937& rng) {
  std::uniform_real_distribution<double> a(-1.2, 1.2);
  VecX<double> t(n);
  for (int i = 0; i < n; ++i) t[i] = a(rng);
  return t;
}

// An elbow flexor and extensor of the paper's arm over a circle at the elbow (radius 2 cm, on link
// 1), the extensor with a side point behind the elbow, and a biarticular muscle with a via point.
std::vector<MusclePath> elbow_wrapping_paths(const ArmParameters& a = {}) {
  std::vector<MusclePath> m(3);
  m[0].points = {{1, Vec2(0.05, 0.03)}, {2, Vec2(0.08, 0.01)}};
  m[0].wraps = {{1, 1, Vec2(a.L1, 0), 0.02, std::nullopt}};
  m[1].points = {{1, Vec2(0.05, -0.03)}, {2, Vec2(0.06, -0.01)}};
  m[1].wraps = {{1, 1, Vec2(a.L1, 0), 0.02, Vec2(a.L1, -0.05)}};
  m[2].points = {{0, Vec2(-0.03, -0.02)}, {1, Vec2(0.2, -0.035)}, {2, Vec2(0.05, -0.01)}};
  m[2].wraps = {{2, 1, Vec2(a.L1, 0), 0.025, Vec2(a.L1, -0.05)}};
  return m;
}

// The two-link chain is the paper's arm: M, C thetadot, C, x and J of model/arm.hpp.
TEST(Chain, TwoLinksAreThePapersArm) {
  const ArmParameters a;
  const Chain c = paper_chain(a);
  for (const Vec2& th : test::random_configurations(50)) {
    const Frames<double> f = frames(c, vec(th));
    const Vec2 w(0.7, -1.3);
    const Trig t(th);
    EXPECT_TRUE(MatricesNear(mass_matrix(c, f), mass_matrix(a, t), 1e-15));
    EXPECT_TRUE(MatricesNear(coriolis_term(c, f, vec(w)), coriolis_term(a, t, w), 1e-14));
    EXPECT_TRUE(MatricesNear(coriolis_matrix(c, f, vec(w)), coriolis_matrix(a, t, w), 1e-14));
    EXPECT_TRUE(MatricesNear(end_point(c, f), end_point(a, t), 1e-15));
    EXPECT_TRUE(MatricesNear(jacobian(c, f), jacobian(a, t), 1e-15));
  }
  EXPECT_TRUE(MatricesNear(damping_matrix(c), damping_matrix(a), 0));
}

// Its six straight muscles are those of docs/model.md: q, W and the Hessians of q.
TEST(Chain, StraightPathsAreTheSpecsMuscles) {
  const ArmParameters a;
  const Chain c = paper_chain(a);
  const std::vector<MusclePath> paths = paper_paths(a);
  const MuscleArrangement arrangement = default_arrangement(a);
  EXPECT_NO_THROW(validate(c, paths));
  for (const Vec2& th : test::random_configurations(50, 7)) {
    const MusclePathsKinematics<double> k = muscle_paths_kinematics(paths, frames(c, vec(th)));
    const MuscleKinematics ref = muscle_kinematics(arrangement, th);
    EXPECT_TRUE(MatricesNear(k.q, ref.q, 1e-15));
    EXPECT_TRUE(MatricesNear(k.W, ref.W, 1e-14));
    for (int i = 0; i < 6; ++i) EXPECT_TRUE(MatricesNear(k.q_hessian[i], ref.q_hessian[i], 1e-13)) << "muscle " << i;
  }
}

// W, dW/dt and the Hessians of q against central differences on seeded random arms with via
// points (n = 2..5, m = n+1..12).
TEST(Chain, MuscleDerivativesMatchFiniteDifferences) {
  std::mt19937 rng(2026);
  double worst_w = 0, worst_h = 0, worst_rate = 0;
  for (int n = 2; n <= 5; ++n)
    for (int m = n + 1; m <= 12; m += 3) {
      const RandomArm arm = random_arm(n, m, 100 * n + m);
      ASSERT_NO_THROW(validate(arm.chain, arm.muscles));
      for (int trial = 0; trial < 5; ++trial) {
        const VecX<double> th = random_angles(n, rng), w = random_angles(n, rng);
        const auto at = [&](const VecX<double>& t) {
          return muscle_paths_kinematics(arm.muscles, frames(arm.chain, t));
        };
        const MusclePathsKinematics<double> k = at(th);
        const double h = 1e-6;
        for (int l = 0; l < n; ++l) {
          VecX<double> tp = th, tm = th;
          tp[l] += h;
          tm[l] -= h;
          const auto kp = at(tp), km = at(tm);
          const VecX<double> dq = (kp.q - km.q) / (2 * h);  // -W row l
          worst_w = test::worst(worst_w, (dq + k.W.row(l).transpose()).cwiseAbs().maxCoeff<Eigen::PropagateNaN>());
          for (int i = 0; i < m; ++i) {
            const VecX<double> dgrad = (-kp.W.col(i) + km.W.col(i)) / (2 * h);  // d(dq_i)/dtheta_l
            worst_h = test::worst(worst_h, (dgrad - k.q_hessian[i].col(l)).cwiseAbs().maxCoeff<Eigen::PropagateNaN>());
          }
        }
        // dW/dt along w: the derivative of W(theta + s w) at s = 0.
        const MatX<double> rate = (at(th + h * w).W - at(th - h * w).W) / (2 * h);
        worst_rate =
            test::worst(worst_rate, (rate - muscle_jacobian_rate(k, w)).cwiseAbs().maxCoeff<Eigen::PropagateNaN>());
      }
    }
  EXPECT_LT(worst_w, 1e-8);
  EXPECT_LT(worst_h, 1e-6);
  EXPECT_LT(worst_rate, 1e-6);
}

// M and C against the Lagrangian: T = 1/2 sum m_i |c_i'|^2 + I_i phi_i'^2 with c_i' by differences
// of the positions, C thetadot = dM/dt thetadot - 1/2 d(thetadot^T M thetadot)/dtheta with dM/dt by
// differences, dM/dtheta by differences, and dM/dt - 2C skew-symmetric.
TEST(Chain, DynamicsMatchTheLagrangian) {
  std::mt19937 rng(99);
  for (int n = 1; n <= 6; ++n) {
    const Chain c = random_arm(n, 0, 7 * n).chain;
    for (int trial = 0; trial < 5; ++trial) {
      const VecX<double> th = random_angles(n, rng), w = random_angles(n, rng);
      const Frames<double> f = frames(c, th);
      const MatX<double> M = mass_matrix(c, f);
      const double h = 1e-6;
      // Kinetic energy from the motion of the centres of mass.
      const auto coms = [&](const VecX<double>& t) { return centres_of_mass(c, frames(c, t)); };
      const auto cp = coms(th + h * w), cm = coms(th - h * w);
      double T = 0, phi_dot = 0;
      for (int i = 0; i < n; ++i) {
        phi_dot += w[i];
        T += 0.5 * c.links[i].mass * ((cp[i] - cm[i]) / (2 * h)).squaredNorm() +
             0.5 * c.links[i].inertia * phi_dot * phi_dot;
      }
      EXPECT_NEAR(0.5 * w.dot(M * w), T, 1e-8 * T);
      // dM/dtheta and C.
      const auto dM = mass_matrix_derivatives(c, f);
      MatX<double> Mdot = MatX<double>::Zero(n, n);
      VecX<double> dT(n);
      for (int l = 0; l < n; ++l) {
        VecX<double> tp = th, tm = th;
        tp[l] += h;
        tm[l] -= h;
        const MatX<double> Mp = mass_matrix(c, frames(c, tp)), Mm = mass_matrix(c, frames(c, tm));
        EXPECT_TRUE(MatricesNear(dM[l], (Mp - Mm) / (2 * h), 1e-8)) << "n = " << n << ", l = " << l;
        Mdot += dM[l] * w[l];
        dT[l] = 0.5 * w.dot((Mp - Mm) / (2 * h) * w);
      }
      const VecX<double> Cw = coriolis_term(c, f, w);
      EXPECT_TRUE(MatricesNear(Cw, VecX<double>(Mdot * w - dT), 1e-7)) << "n = " << n;
      const MatX<double> C = coriolis_matrix(c, f, w);
      EXPECT_TRUE(MatricesNear(VecX<double>(C * w), Cw, 1e-13)) << "n = " << n;
      const MatX<double> S = Mdot - 2 * C;
      EXPECT_TRUE(MatricesNear(S, MatX<double>(-S.transpose()), 1e-13)) << "n = " << n;
    }
  }
}

// The undamped, unforced chain conserves its kinetic energy: RK4 at 0.1 ms over 10 s of a
// three-link and a five-link chain, relative drift below 1e-9.
TEST(Chain, TheFreeChainConservesEnergy) {
  for (int n : {3, 5}) {
    Chain c = random_arm(n, 0, 41 + n).chain;
    for (Link& l : c.links) l.viscosity = 0;
    std::mt19937 rng(n);
    const VecX<double> th0 = random_angles(n, rng), w0 = random_angles(n, rng);
    const auto energy = [&](const VecX<double>& th, const VecX<double>& w) {
      return 0.5 * w.dot(mass_matrix(c, frames(c, th)) * w);
    };
    const auto rhs = [&](const VecX<double>& y) {
      const VecX<double> th = y.head(n), w = y.tail(n);
      const Frames<double> f = frames(c, th);
      VecX<double> dy(2 * n);
      dy.head(n) = w;
      dy.tail(n) = mass_matrix(c, f).ldlt().solve(-coriolis_term(c, f, w));  // (17) with tau = 0, D = 0
      return dy;
    };
    VecX<double> y(2 * n);
    y << th0, w0;
    const double E0 = energy(th0, w0), dt = 1e-4;
    double drift = 0;
    for (int k = 0; k < 100000; ++k) {
      const VecX<double> k1 = rhs(y), k2 = rhs(y + dt / 2 * k1), k3 = rhs(y + dt / 2 * k2), k4 = rhs(y + dt * k3);
      y += dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4);
      if (k % 1000 == 999) drift = test::worst(drift, std::abs(energy(y.head(n), y.tail(n)) - E0) / E0);
    }
    EXPECT_LT(drift, 1e-9) << "n = " << n;
  }
}

// The same templates on Eigen's AutoDiffScalar: the exact gradient of q is -W, and of the kinetic
// energy 1/2 w^T M w along w is dT/dtheta.
TEST(Chain, AutoDiffGivesTheAnalyticDerivatives) {
  using AD = Eigen::AutoDiffScalar<Eigen::VectorXd>;
  const RandomArm arm = random_arm(3, 7, 5);
  std::mt19937 rng(3);
  const VecX<double> th = random_angles(3, rng), w = random_angles(3, rng);
  VecX<AD> t(3);
  for (int i = 0; i < 3; ++i) t[i] = AD(th[i], 3, i);
  const Frames<AD> fa = frames(arm.chain, t);
  const MusclePathsKinematics<double> k = muscle_paths_kinematics(arm.muscles, frames(arm.chain, th));
  for (int i = 0; i < 7; ++i) {
    const PathKinematics<AD> p = path_kinematics(arm.muscles[i], fa);
    EXPECT_NEAR(p.q.value(), k.q[i], 1e-15);
    EXPECT_TRUE(MatricesNear(p.q.derivatives(), VecX<double>(-k.W.col(i)), 1e-14)) << "muscle " << i;
  }
  // Over wrapping circles too: the elbow muscles at configurations where they wrap.
  const Chain c = paper_chain();
  int wrapped = 0;
  for (const Vec2& th2 : {Vec2(0.2, 1.2), Vec2(-0.4, 2.0), Vec2(0.5, -0.2)}) {
    VecX<AD> t2(2);
    for (int i = 0; i < 2; ++i) t2[i] = AD(th2[i], 2, i);
    for (const MusclePath& p : elbow_wrapping_paths()) {
      const PathKinematics<AD> pa = path_kinematics(p, frames(c, t2));
      const PathKinematics<double> pd = path_kinematics(p, frames(c, vec(th2)));
      wrapped += pd.wrapped;
      EXPECT_NEAR(pa.q.value(), pd.q, 1e-15);
      EXPECT_TRUE(MatricesNear(pa.q.derivatives(), pd.gradient, 1e-14));
    }
  }
  EXPECT_GT(wrapped, 2);
  const MatX<AD> Ma = mass_matrix(arm.chain, fa);
  const VecX<AD> wa = w.cast<AD>();
  const AD T = 0.5 * wa.dot(Ma * wa);
  const auto dM = mass_matrix_derivatives(arm.chain, frames(arm.chain, th));
  for (int l = 0; l < 3; ++l) EXPECT_NEAR(T.derivatives()[l], 0.5 * w.dot(dM[l] * w), 1e-14);
}

// Over a wrapping circle, W and the Hessians of q against central differences wherever the wrap's
// state is the same at every point of the stencil; and the circle is used (in both states).
TEST(Chain, WrappedPathsMatchFiniteDifferences) {
  const Chain c = paper_chain();
  const std::vector<MusclePath> paths = elbow_wrapping_paths();
  ASSERT_NO_THROW(validate(c, paths));
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> t1(-1, 1), t2(-0.3, 2.6);
  double worst_w = 0, worst_h = 0;
  int wrapped = 0, straight = 0;
  for (int trial = 0; trial < 400; ++trial) {
    const VecX<double> th = vec(Vec2(t1(rng), t2(rng)));
    const double h = 1e-6;
    for (const MusclePath& p : paths) {
      const PathKinematics<double> k = path_kinematics(p, frames(c, th));
      bool same = true;
      std::vector<PathKinematics<double>> plus, minus;
      for (int l = 0; l < 2; ++l) {
        VecX<double> tp = th, tm = th;
        tp[l] += h;
        tm[l] -= h;
        plus.push_back(path_kinematics(p, frames(c, tp)));
        minus.push_back(path_kinematics(p, frames(c, tm)));
        same = same && plus.back().wrapped == k.wrapped && minus.back().wrapped == k.wrapped;
      }
      if (!same) continue;
      (k.wrapped ? wrapped : straight) += 1;
      for (int l = 0; l < 2; ++l) {
        worst_w = test::worst(worst_w, std::abs((plus[l].q - minus[l].q) / (2 * h) - k.gradient[l]));
        worst_h = test::worst(worst_h, ((plus[l].gradient - minus[l].gradient) / (2 * h) - k.hessian.col(l))
                                           .cwiseAbs()
                                           .maxCoeff<Eigen::PropagateNaN>());
      }
    }
  }
  EXPECT_GT(wrapped, 200);
  EXPECT_GT(straight, 100);
  EXPECT_LT(worst_w, 1e-8);
  EXPECT_LT(worst_h, 1e-8);
  std::printf("wrapped paths against differences (%d wrapped, %d straight): |dW| %.2g m, |dH| %.2g m\n", wrapped,
              straight, worst_w, worst_h);
}

// Where a muscle leaves its circle, q and W are continuous: each switch between wrapped and straight
// found along the elbow angle, bracketed by bisection to 1e-12 rad, has steps of q and W of that
// order (the flexor without a side point, the extensor with one).
TEST(Chain, AWrappedPathIsContinuousWhereItLeavesTheCircle) {
  const Chain c = paper_chain();
  const std::vector<MusclePath> paths = elbow_wrapping_paths();
  const auto at = [&](const MusclePath& p, double t2) { return path_kinematics(p, frames(c, vec(Vec2(0.2, t2)))); };
  int switches = 0;
  double worst_q = 0, worst_w = 0;
  for (int i = 0; i < 2; ++i)
    for (double t2 = -0.3; t2 < 2.6; t2 += 1e-3) {
      double lo = t2, hi = t2 + 1e-3;
      const int state = at(paths[i], lo).wrapped;
      if (at(paths[i], hi).wrapped == state) continue;
      for (int k = 0; k < 60 && hi - lo > 1e-12; ++k) {
        const double mid = 0.5 * (lo + hi);
        (at(paths[i], mid).wrapped == state ? lo : hi) = mid;
      }
      ++switches;
      // Finite at and around the switch, where the tangent points all but meet (an acos of their
      // normalised dot product, rounded above 1, gave NaN there).
      for (int k = -3000; k <= 3000; ++k) {
        const PathKinematics<double> z = at(paths[i], lo + k * 4e-16);
        ASSERT_TRUE(std::isfinite(z.q) && z.gradient.allFinite() && z.hessian.allFinite()) << "theta2 = " << lo;
      }
      const PathKinematics<double> a = at(paths[i], lo), b = at(paths[i], hi);
      worst_q = test::worst(worst_q, std::abs(b.q - a.q));
      worst_w = test::worst(worst_w, (b.gradient - a.gradient).cwiseAbs().maxCoeff<Eigen::PropagateNaN>());
    }
  EXPECT_GE(switches, 2);
  EXPECT_LT(worst_q, 1e-12);
  EXPECT_LT(worst_w, 1e-9);
  std::printf("%d switches between wrapped and straight: |dq| %.2g m, |dW| %.2g m across them\n", switches, worst_q,
              worst_w);
}

// With a side point the path is not continuous everywhere: where the straight segment passes the
// circle on the side away from the side point without touching it, MuJoCo's rule (and so this one)
// switches to wrapping round the side point's side, and q jumps. The extensor does so near
// theta2 = -2.98 (the elbow bent far back): kept visible here, and said in docs/arms.md.
TEST(Chain, ASidePointMakesTheWrapJumpWhereTheSegmentPassesTheOtherSide) {
  const Chain c = paper_chain();
  const MusclePath p = elbow_wrapping_paths()[1];
  double jump = 0, at_theta2 = 0;
  PathKinematics<double> last = path_kinematics(p, frames(c, vec(Vec2(0.2, -3.1))));
  for (double t2 = -3.1; t2 < -2.5; t2 += 1e-5) {
    const PathKinematics<double> k = path_kinematics(p, frames(c, vec(Vec2(0.2, t2))));
    if (std::abs(k.q - last.q) > jump) jump = std::abs(k.q - last.q), at_theta2 = t2;
    last = k;
  }
  EXPECT_GT(jump, 0.1);
  EXPECT_NEAR(at_theta2, -2.98, 0.01);
}

TEST(Chain, ValidationNamesTheFieldAndTheRule) {
  const Chain c = paper_chain();
  std::vector<MusclePath> p = paper_paths();
  p[2].points = {{1, Vec2(0.1, 0.02)}, {1, Vec2(0.2, 0.02)}};
  test::ExpectInputError([&] { validate(c, p); }, {"muscles[3].points", "lie on body 1", "span at least one joint"});
  p = paper_paths();
  p[0].points.insert(p[0].points.begin() + 1, BodyPoint{2, Vec2(0.05, 0.01)});
  test::ExpectInputError([&] { validate(c, p); }, {"muscles[1].points[3].body", "before the body 2"});
  p = paper_paths();
  p[1].points.push_back(p[1].points.back());
  test::ExpectInputError([&] { validate(c, p); },
                         {"muscles[2].points[3].point", "comes within 0 m", "a segment needs a length"});
  p = paper_paths();
  p[4].points[1].body = 3;
  test::ExpectInputError([&] { validate(c, p); }, {"muscles[5].points[2].body = 3", "0 (the base) to 2"});
  Chain bad = c;
  bad.links[1].mass = 0;
  test::ExpectInputError([&] { validate(bad, paper_paths()); }, {"links[2].mass = 0 kg", "[0.001, 1000]"});
  bad.links.clear();
  test::ExpectInputError([&] { validate(bad, {}); }, {"links has 0 links", "1 to 6"});
  p = elbow_wrapping_paths();
  p[1].wraps[0].side = Vec2(0.315, -0.01);
  test::ExpectInputError([&] { validate(c, p); }, {"muscles[2].wraps[1].side", "inside the circle"});
  p = elbow_wrapping_paths();
  p[0].wraps[0].radius = 0.2;
  test::ExpectInputError([&] { validate(c, p); },
                         {"muscles[1].points[2]", "of the centre of the wrapping circle wraps[1] (radius 0.2 m)"});
  p = elbow_wrapping_paths();
  p[2].wraps[0].body = 0;
  test::ExpectInputError([&] { validate(c, p); }, {"muscles[3].wraps[1].body = 0", "1 to 2"});
  p = elbow_wrapping_paths();
  p[2].wraps.push_back(p[2].wraps[0]);
  test::ExpectInputError([&] { validate(c, p); }, {"muscles[3].wraps[2].segment = 2", "has a wrapping circle"});
  test::ExpectInputError([&] { muscle_paths_of(paper_printed_arrangement(ArmParameters{})); },
                         {"\"paper-printed\" has no attachment points"});
}

}  // namespace
}  // namespace mskstab::model
