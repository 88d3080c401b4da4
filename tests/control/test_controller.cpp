#include "mskstab/control/controller.hpp"

#include <fmt/format.h>

#include "helpers.hpp"

namespace mskstab::control {
namespace {

const model::ArmModel kModel = model::paper_model();
const Vec2 kTarget(-0.2, 0.2);

TEST(Controller, TableFourDefaults) {
  const ControllerOptions o;
  EXPECT_EQ(o.kind, ControllerKind::FbFf);
  EXPECT_EQ(o.fbff.kp, Vec2(12, 12));
  EXPECT_EQ(o.fbff.kv, Vec2(2.5, 2.5));
  EXPECT_EQ(o.fbff.gamma, 200);
  EXPECT_EQ(o.ff.gamma, 350);
  EXPECT_EQ(o.fb.kp, Vec2(80, 80));
  EXPECT_EQ(o.fb.kv, Vec2(10, 10));
  EXPECT_EQ(o.delay, 0.3);
}

TEST(Controller, ResolvedControllerCarriesOnlyItsOwnTerms) {
  ControllerOptions o;
  const Controller fbff = make_controller(kModel, o, kTarget, model::Branch::Up);
  EXPECT_GT(fbff.v_d.minCoeff(), 0.0);
  EXPECT_EQ(fbff.kp, Vec2(12, 12));
  o.kind = ControllerKind::Ff;
  const Controller ff = make_controller(kModel, o, kTarget, model::Branch::Up);
  EXPECT_EQ(ff.kp, Vec2::Zero());
  EXPECT_TRUE(test::MatricesNear(ff.v_d, Vec6(fbff.v_d * 350.0 / 200.0), 1e-12));  // gamma scales v_d
  o.kind = ControllerKind::Fb;
  const Controller fb = make_controller(kModel, o, kTarget, model::Branch::Up);
  EXPECT_EQ(fb.v_d, Vec6::Zero());
}

TEST(Controller, FeedbackTensionIsJhatTimesForce) {
  const Vec2 th(0.3, 1.4);
  const Mat26 W = model::muscle_jacobian(kModel.muscles, th);
  const Mat2 J = model::jacobian(kModel.arm, th);
  const Vec2 f(1.5, -2.0);
  EXPECT_TRUE(test::MatricesNear(feedback_tension(W, J, f), Vec6(-model::jhat(W, J) * f), 1e-12));  // (16)
}

// u_b (16) split as a + B thetadot: the sum is feedback_tension's u_b, and the rates of a and B
// match central differences along thetadot.
TEST(Controller, FeedbackSplitSumsToTheTensionAndItsRatesMatchFiniteDifferences) {
  const model::ArmModel m = model::paper_model();
  const Vec2 th(0.5, 1.4), w(0.9, -1.3), x_d(-0.2, 0.25), kp(12, 20), kv(2.5, 4);
  auto split = [&](const Vec2& theta) {
    const model::Trig tr(theta);
    Mat26 W, Wdot;
    model::muscle_jacobian_and_rate(m.muscles, tr, w, W, Wdot);
    const Mat2 J = model::jacobian(m.arm, tr), Jdot = model::jacobian_rate(m.arm, tr, w);
    return control::feedback_split(W, Wdot, J, Jdot, model::end_point(m.arm, tr) - x_d, J * w, kp, kv);
  };
  const control::FeedbackSplit s = split(th);
  const Mat2 J = model::jacobian(m.arm, th);
  const Vec6 u = control::feedback_tension(model::muscle_jacobian(m.muscles, th), J,
                                           kp.cwiseProduct(model::end_point(m.arm, th) - x_d) + kv.cwiseProduct(J * w));
  EXPECT_LT((s.a + s.B * w - u).norm(), 1e-12 * u.norm());
  const double h = 1e-6;
  const control::FeedbackSplit p = split(th + h * w), n = split(th - h * w);
  const Vec6 a_fd = (p.a - n.a) / (2 * h);
  const Mat62 B_fd = (p.B - n.B) / (2 * h);
  EXPECT_LT((s.a_rate - a_fd).norm(), 1e-7 * (1 + a_fd.norm()));
  EXPECT_LT((s.B_rate - B_fd).norm(), 1e-7 * (1 + B_fd.norm()));
}

TEST(Controller, ClampCutsPushesAndTheUpperLimit) {
  Controller c;
  c.tension_max = 100;
  Vec6 a;
  a << -1, 0, 50, 150, 100, 3;
  EXPECT_TRUE(apply_clamp(c, a));
  Vec6 expect;
  expect << 0, 0, 50, 100, 100, 3;
  EXPECT_EQ(a, expect);
  c.clamp = false;
  a << -1, 0, 50, 150, 100, 3;
  EXPECT_FALSE(apply_clamp(c, a));
  EXPECT_EQ(a[0], -1);
}

// Issue 24: FB has no internal force, so every tension is zero at the target and the clamp cuts
// one muscle of each antagonist pair for any small error; FB+FF's v_d > 0 keeps the clamp off near
// the target, unless the upper limit is at or below a v_d_i; without the clamp nothing is cut.
TEST(Controller, ClampIsActiveAtTheTargetWhereAnyVdSitsOnOrOutsideTheClampInterval) {
  ControllerOptions o;
  const Controller fbff = make_controller(kModel, o, kTarget, model::Branch::Up);
  EXPECT_FALSE(clamp_active_at_target(fbff));
  EXPECT_EQ(linearisation_describes(fbff), "arm");
  o.kind = ControllerKind::Fb;
  const Controller fb = make_controller(kModel, o, kTarget, model::Branch::Up);
  EXPECT_TRUE(clamp_active_at_target(fb));
  EXPECT_EQ(muscles_clamped_at_target(fb), (std::vector<int>{0, 1, 2, 3, 4, 5}));
  EXPECT_EQ(linearisation_describes(fb),
            "unclamped arm (the tension clamp is active at the target: v_d_i = 0 for muscles 1, 2, 3, 4, 5, 6)");
  Controller c = fb;
  c.clamp = false;
  EXPECT_FALSE(clamp_active_at_target(c));
  c = fbff;
  c.clamp = false;
  EXPECT_FALSE(clamp_active_at_target(c));
  c = fbff;  // an upper limit at the largest v_d_i: cut there however small the error
  int top = 0;
  c.tension_max = c.v_d.maxCoeff(&top);
  EXPECT_EQ(muscles_clamped_at_target(c), std::vector<int>{top});
  EXPECT_NE(linearisation_describes(c).find(
                fmt::format("v_d_i >= tension_max = {:g} N for muscles {}", c.tension_max, top + 1)),
            std::string::npos);
}

TEST(Controller, GainsThatAreNotPositiveDefiniteAreRejected) {
  ControllerOptions o;
  o.fbff.kp = Vec2(12, -1);
  test::ExpectInputError([&] { o.validate(); }, {"fbff.kp[2] = -1", "positive definite"});
  o = {};
  o.fb.kv = Vec2(0, 10);
  test::ExpectInputError([&] { o.validate(); }, {"fb.kv[1] = 0", "positive definite"});
  o = {};
  o.ff.gamma = 0;
  test::ExpectInputError([&] { o.validate(); }, {"ff.gamma = 0", "in (0, 100000]"});
}

TEST(Controller, NegativeDelayIsRejected) {
  ControllerOptions o;
  o.delay = -0.1;
  test::ExpectInputError([&] { o.validate(); }, {"delay = -0.1", ">= 0"});
}

TEST(Controller, NonPositiveInternalForceIsRejected) {
  ControllerOptions o;
  Vec6 k = Vec6::Zero();
  k[0] = 200;
  o.fbff.k_e = std::vector<double>(k.data(), k.data() + 6);
  const Vec6 v = model::internal_force(
      model::muscle_jacobian(kModel.muscles, model::inverse_kinematics(kModel.arm, kTarget, model::Branch::Up)), k);
  ASSERT_LE(v.minCoeff(), 0.0);  // the premise of the test
  test::ExpectInputError([&] { make_controller(kModel, o, kTarget, model::Branch::Up); },
                         {"fbff.k_e gives v_d[", "must be > 0"});
}

TEST(Controller, RankDeficientArrangementIsRejected) {
  // Six muscles across joint 1 only: W has a zero second row.
  std::array<model::MuscleAttachment, 6> att;
  for (int i = 0; i < 6; ++i)
    att[i] = {model::Body::Base, Vec2(0.01 * (i + 1), 0.002 * (i % 2 ? 1 : -1)), model::Body::Link1, Vec2(0.15, 0.004)};
  model::ArmModel m = kModel;
  m.muscles = model::arrangement_from_attachments("custom", m.arm, att);
  test::ExpectInputError([&] { make_controller(m, ControllerOptions{}, kTarget, model::Branch::Up); },
                         {"rank < 2", "custom"});
}

TEST(Controller, UnreachableTargetIsRejected) {
  test::ExpectInputError([&] { make_controller(kModel, ControllerOptions{}, Vec2(1.0, 1.0), model::Branch::Up); },
                         {"x_d = (1, 1) m is unreachable", "annulus"});
}

}  // namespace
}  // namespace mskstab::control
