#include "mskstab/model/muscles.hpp"

#include <cmath>

#include "helpers.hpp"

namespace mskstab::model {
namespace {

const ArmParameters kArm{};
const MuscleTable kT{};

// Eq. (4) exactly as printed in the paper (q5 with its -L1 C1).
Vec6 printed_eq4(const Vec2& th) {
  const double C1 = std::cos(th[0]), S1 = std::sin(th[0]), C2 = std::cos(th[1]), S2 = std::sin(th[1]);
  const double C12 = std::cos(th[0] + th[1]), S12 = std::sin(th[0] + th[1]), L1 = kArm.L1;
  const auto& h = kT.h;
  const auto& d = kT.d;
  const auto& s = kT.s;
  const auto& t = kT.t;
  const auto& u = kT.u;
  const auto& b = kT.b;
  Vec6 q;
  q[0] = std::hypot(h[0] + t[0] * C1 - s[0] * S1, d[0] - t[0] * S1 - s[0] * C1);
  q[1] = std::hypot(h[1] - t[1] * C1 - s[1] * S1, d[1] - t[1] * S1 + s[1] * C1);
  q[2] = std::hypot(h[2] + t[2] * C2 - s[2] * S2, d[2] - t[2] * S2 - s[2] * C2);
  q[3] = std::hypot(h[3] - t[3] * C2 - s[3] * S2, d[3] - t[3] * S2 + s[3] * C2);
  q[4] = std::hypot(u[0] + u[2] * C12 - b[2] * S12 - L1 * C1, b[0] - u[2] * S12 - b[2] * C12 - L1 * S1);
  q[5] = std::hypot(u[1] + u[3] * C12 + b[3] * S12 - L1 * C1, b[1] + u[3] * S12 - b[3] * C12 - L1 * S1);
  return q;
}

// The corrected q5 of docs/model.md: +L1 C1 in the first bracket.
double corrected_q5(const Vec2& th) {
  const double C1 = std::cos(th[0]), S1 = std::sin(th[0]);
  const double C12 = std::cos(th[0] + th[1]), S12 = std::sin(th[0] + th[1]), L1 = kArm.L1;
  return std::hypot(kT.u[0] + kT.u[2] * C12 - kT.b[2] * S12 + L1 * C1,
                    kT.b[0] - kT.u[2] * S12 - kT.b[2] * C12 - L1 * S1);
}

Mat26 fd_W(const MuscleArrangement& m, const Vec2& th, double h = 1e-6) {
  Mat26 W;
  for (int k = 0; k < 2; ++k) {
    Vec2 p = th, n = th;
    p[k] += h;
    n[k] -= h;
    W.row(k) = -(muscle_lengths(m, p) - muscle_lengths(m, n)).transpose() / (2 * h);
  }
  return W;
}

TEST(Muscles, DefaultArrangementMatchesEquationFourWithCorrectedQ5) {
  const MuscleArrangement m = default_arrangement(kArm);
  for (const Vec2& th : test::random_configurations(200)) {
    const Vec6 q = muscle_lengths(m, th), ref = printed_eq4(th);
    for (int i : {0, 1, 2, 3, 5}) EXPECT_NEAR(q[i], ref[i], 1e-12) << "muscle " << i + 1;
    EXPECT_NEAR(q[4], corrected_q5(th), 1e-12);
  }
}

TEST(Muscles, PaperPrintedArrangementIsEquationFourLiterally) {
  const MuscleArrangement m = paper_printed_arrangement(kArm);
  EXPECT_FALSE(m.attachments.has_value());
  for (const Vec2& th : test::random_configurations(200))
    EXPECT_TRUE(test::MatricesNear(muscle_lengths(m, th), printed_eq4(th), 1e-12));
}

TEST(Muscles, PrintedQ5DiffersFromTheGeometry) {
  const Vec2 th(1.0, 1.0);
  EXPECT_GT(std::abs(printed_eq4(th)[4] - corrected_q5(th)), 1e-3);
}

class MuscleDerivatives : public ::testing::TestWithParam<std::string> {
 protected:
  MuscleArrangement arrangement() const {
    return GetParam() == "default" ? default_arrangement(kArm) : paper_printed_arrangement(kArm);
  }
};

TEST_P(MuscleDerivatives, WMatchesCentralDifferencesOfQ) {
  const MuscleArrangement m = arrangement();
  for (const Vec2& th : test::random_configurations(150, 99))
    EXPECT_LE(test::relative_error(muscle_jacobian(m, th), fd_W(m, th)), 1e-7) << th.transpose();
}

TEST_P(MuscleDerivatives, HessianOfQMatchesCentralDifferencesOfW) {
  const MuscleArrangement m = arrangement();
  for (const Vec2& th : test::random_configurations(150, 5)) {
    const MuscleKinematics k = muscle_kinematics(m, th);
    EXPECT_TRUE(test::MatricesNear(k.W, muscle_jacobian(m, th), 1e-15));
    EXPECT_TRUE(test::MatricesNear(k.q, muscle_lengths(m, th), 1e-15));
    const double h = 1e-6;
    for (int j = 0; j < 2; ++j) {
      Vec2 p = th, n = th;
      p[j] += h;
      n[j] -= h;
      const Mat26 dW = (muscle_jacobian(m, p) - muscle_jacobian(m, n)) / (2 * h);  // d W / d theta_j
      for (int i = 0; i < 6; ++i) {
        const Vec2 fd = -dW.col(i);  // d^2 q_i / dtheta dtheta_j
        EXPECT_LE(test::relative_error(k.q_hessian[i].col(j), fd, 1e-3), 1e-7) << "muscle " << i + 1;
      }
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Arrangements, MuscleDerivatives, ::testing::Values("default", "paper-printed"));

// dW/dt along thetadot = w against central differences of W along w, for the packed form (the
// default arrangement) and for the general path (the printed q5).
TEST(Muscles, JacobianRateMatchesFiniteDifferencesAlongTheVelocity) {
  for (const MuscleArrangement& m : {default_arrangement(kArm), paper_printed_arrangement(kArm)})
    for (const Vec2& th : {Vec2(0.3, 1.2), Vec2(-0.4, 0.6), Vec2(1.1, 2.3)}) {
      const Vec2 w(0.7, -1.9);
      Mat26 W, Wdot;
      muscle_jacobian_and_rate(m, Trig(th), w, W, Wdot);
      const double h = 1e-6;
      const Mat26 fd = (muscle_jacobian(m, Vec2(th + h * w)) - muscle_jacobian(m, Vec2(th - h * w))) / (2 * h);
      EXPECT_TRUE(test::MatricesNear(W, muscle_jacobian(m, th), 1e-15)) << m.name;
      EXPECT_TRUE(test::MatricesNear(Wdot, fd, 1e-8)) << m.name << " at " << th.transpose();
    }
}

TEST(Muscles, CustomArrangementFromAttachmentsIsAnyStraightMuscle) {
  // A muscle from link 2 back to link 1, written with its bodies swapped, has the same length.
  std::array<MuscleAttachment, 6> att = default_attachments(kArm);
  std::swap(att[2].origin_body, att[2].insertion_body);
  std::swap(att[2].origin, att[2].insertion);
  const MuscleArrangement m = arrangement_from_attachments("custom", kArm, att);
  for (const Vec2& th : test::random_configurations(50))
    EXPECT_TRUE(test::MatricesNear(muscle_lengths(m, th), muscle_lengths(default_arrangement(kArm), th), 1e-14));
}

TEST(Muscles, MuscleOnOneBodyIsRejected) {
  std::array<MuscleAttachment, 6> att = default_attachments(kArm);
  att[3].insertion_body = att[3].origin_body;
  test::ExpectInputError([&] { arrangement_from_attachments("custom", kArm, att); },
                         {"muscle 4", "two different bodies"});
}

TEST(Muscles, TableValidation) {
  MuscleTable t;
  t.t[2] = 0;
  test::ExpectInputError([&] { within("muscles", [&] { validate_fields(t); }); }, {"muscles.t[3]", "(0, 10]"});
}

}  // namespace
}  // namespace mskstab::model
