#include "mskstab/model/muscles.hpp"

#include <cmath>

#include "mskstab/error.hpp"
#include "mskstab/model/internal/muscle_jacobian.hpp"

namespace mskstab::model {

namespace {

// Columns of MuscleLine::a and ::b.
constexpr int kPhi1 = 0, kPhi2 = 1, kPhi12 = 2;

// Position of a body-fixed point in the frame of `frame` (Base or Link1), as a MuscleLine
// (a constant plus cos/sin terms).
MuscleLine point_in_frame(const ArmParameters& arm, Body body, const Vec2& p, Body frame) {
  MuscleLine r;
  const Vec2 perp(-p[1], p[0]);  // R(phi) p = cos(phi) p + sin(phi) perp
  if (frame == Body::Base) {
    switch (body) {
      case Body::Base:
        r.c = p;
        break;
      case Body::Link1:
        r.a.col(kPhi1) = p;
        r.b.col(kPhi1) = perp;
        break;
      case Body::Link2:
        r.a.col(kPhi1) = Vec2(arm.L1, 0.0);
        r.b.col(kPhi1) = Vec2(0.0, arm.L1);
        r.a.col(kPhi12) = p;
        r.b.col(kPhi12) = perp;
        break;
    }
  } else {  // link 1 frame: link 2 points are (L1, 0) + R(theta2) p
    if (body == Body::Link1) {
      r.c = p;
    } else {
      r.c = Vec2(arm.L1, 0.0);
      r.a.col(kPhi2) = p;
      r.b.col(kPhi2) = perp;
    }
  }
  return r;
}

struct LineEval {
  Vec2 r, r1, r2;  // r and dr/dtheta_k
};

inline LineEval eval_line(const MuscleLine& m, const Trig& t) {
  const Eigen::Vector3d cs(t.c1, t.c2, t.c12), sn(t.s1, t.s2, t.s12);
  LineEval e;
  e.r.noalias() = m.c + m.a * cs + m.b * sn;
  const Vec2 d12 = -m.a.col(kPhi12) * t.s12 + m.b.col(kPhi12) * t.c12;
  e.r1 = -m.a.col(kPhi1) * t.s1 + m.b.col(kPhi1) * t.c1 + d12;
  e.r2 = -m.a.col(kPhi2) * t.s2 + m.b.col(kPhi2) * t.c2 + d12;
  return e;
}

inline Vec2 perp(const Vec2& v) { return {-v[1], v[0]}; }

}  // namespace

std::array<MuscleAttachment, 6> default_attachments(const ArmParameters& arm, const MuscleTable& T) {
  const double L1 = arm.L1;
  // Spec, "Muscles (eq. 4-6), as attachment points".
  return {{
      {Body::Base, {-T.h[0], T.d[0]}, Body::Link1, {T.t[0], T.s[0]}},
      {Body::Base, {T.h[1], T.d[1]}, Body::Link1, {T.t[1], -T.s[1]}},
      {Body::Link1, {L1 - T.h[2], T.d[2]}, Body::Link2, {T.t[2], T.s[2]}},
      {Body::Link1, {L1 + T.h[3], T.d[3]}, Body::Link2, {T.t[3], -T.s[3]}},
      {Body::Base, {-T.u[0], T.b[0]}, Body::Link2, {T.u[2], T.b[2]}},
      {Body::Base, {T.u[1], T.b[1]}, Body::Link2, {-T.u[3], T.b[3]}},
  }};
}

MuscleLine line_from_attachment(const ArmParameters& arm, const MuscleAttachment& m, int index) {
  require(
      m.origin_body != m.insertion_body,
      "Invalid muscles: muscle {} has origin_body = insertion_body = \"{}\"; a muscle must join two different bodies.",
      index + 1, mskstab::to_string(m.origin_body));
  const Body frame = std::min(m.origin_body, m.insertion_body) == Body::Base ? Body::Base : Body::Link1;
  const MuscleLine o = point_in_frame(arm, m.origin_body, m.origin, frame);
  const MuscleLine i = point_in_frame(arm, m.insertion_body, m.insertion, frame);
  MuscleLine r;  // insertion - origin
  r.c = i.c - o.c;
  r.a = i.a - o.a;
  r.b = i.b - o.b;
  return r;
}

MuscleArrangement arrangement_from_attachments(const std::string& name, const ArmParameters& arm,
                                               const std::array<MuscleAttachment, 6>& attachments) {
  std::array<MuscleLine, 6> lines;
  for (int i = 0; i < 6; ++i) lines[i] = line_from_attachment(arm, attachments[i], i);
  return MuscleArrangement(name, lines, attachments);
}

MuscleArrangement default_arrangement(const ArmParameters& arm, const MuscleTable& table) {
  return arrangement_from_attachments("default", arm, default_attachments(arm, table));
}

MuscleArrangement paper_printed_arrangement(const ArmParameters& arm, const MuscleTable& T) {
  MuscleArrangement out = default_arrangement(arm, T);
  out.name = "paper-printed";
  out.attachments.reset();
  // Printed q5 = |(u1 + u3 C12 - b3 S12 - L1 C1,  b1 - u3 S12 - b3 C12 - L1 S1)|   (4)
  MuscleLine q5;
  q5.c = Vec2(T.u[0], T.b[0]);
  q5.a.col(kPhi1) = Vec2(-arm.L1, 0.0);
  q5.b.col(kPhi1) = Vec2(0.0, -arm.L1);
  q5.a.col(kPhi12) = Vec2(T.u[2], -T.b[2]);
  q5.b.col(kPhi12) = Vec2(-T.b[2], -T.u[2]);
  std::array<MuscleLine, 6> lines = out.lines();
  lines[4] = q5;
  out.set_lines(lines);
  return out;
}

void MuscleArrangement::set_lines(const std::array<MuscleLine, 6>& lines) {
  lines_ = lines;
  packed_ = PackedLines{};
  for (int i = 0; i < 6; ++i) {
    const MuscleLine& m = lines[i];
    // Rotation form: b_k = perp(a_k), and never theta1 and theta2 together (their cross term would
    // bring in theta2 - theta1).
    bool rotation = true;
    bool used[3];
    for (int k = 0; k < 3; ++k) {
      used[k] = !m.a.col(k).isZero(0) || !m.b.col(k).isZero(0);
      rotation = rotation && (m.b.col(k) - perp(m.a.col(k))).cwiseAbs().maxCoeff() <= 1e-15 * (1 + m.a.col(k).norm());
    }
    if (!rotation || (used[kPhi1] && used[kPhi2])) {
      packed_.general[i] = packed_.any_general = true;
      continue;
    }
    // x . R(phi) y = cos(phi) x.y + sin(phi) x.perp(y)
    double A = m.c.squaredNorm(), B[3] = {0, 0, 0}, C[3] = {0, 0, 0};
    for (int k = 0; k < 3; ++k) {
      const Vec2 ak = m.a.col(k);
      A += ak.squaredNorm();
      B[k] += 2 * m.c.dot(ak);
      C[k] += 2 * m.c.dot(perp(ak));
    }
    // R(theta1) a1 . R(theta1 + theta2) a12 = a1 . R(theta2) a12; likewise R(theta2) a2 . R(theta12) a12.
    const Vec2 a12 = m.a.col(kPhi12);
    B[kPhi2] += 2 * m.a.col(kPhi1).dot(a12);
    C[kPhi2] += 2 * m.a.col(kPhi1).dot(perp(a12));
    B[kPhi1] += 2 * m.a.col(kPhi2).dot(a12);
    C[kPhi1] += 2 * m.a.col(kPhi2).dot(perp(a12));
    packed_.A[i] = A;
    for (int k = 0; k < 3; ++k) {
      packed_.B[k][i] = B[k];
      packed_.C[k][i] = C[k];
    }
  }
}

Vec6 muscle_lengths(const MuscleArrangement& muscles, const Trig& t) {
  internal::PackedEval e;
  internal::eval_packed(muscles.packed(), t, e);
  Vec6 q;
  for (int i = 0; i < 6; ++i) q[i] = std::sqrt(e.q2[i]);  // (4)
  if (muscles.packed().any_general)
    for (int i = 0; i < 6; ++i)
      if (muscles.packed().general[i]) q[i] = eval_line(muscles.lines()[i], t).r.norm();
  return q;
}

void internal::general_jacobian_columns(const MuscleArrangement& muscles, const Trig& t, Mat26& W) {
  for (int i = 0; i < 6; ++i)
    if (muscles.packed().general[i]) {
      const LineEval l = eval_line(muscles.lines()[i], t);
      const double inv_q = 1.0 / l.r.norm();
      W(0, i) = -l.r.dot(l.r1) * inv_q;  // (5)
      W(1, i) = -l.r.dot(l.r2) * inv_q;
    }
}

Mat26 muscle_jacobian(const MuscleArrangement& muscles, const Trig& t) { return internal::muscle_jacobian(muscles, t); }

void muscle_jacobian_and_rate(const MuscleArrangement& muscles, const Trig& t, const Vec2& w, Mat26& W, Mat26& Wdot) {
  const PackedLines& p = muscles.packed();
  double w_[2][6], wd[2][6];
  formulas::packed_muscle_jacobian(p, t, w[0], w[1], w_, wd);
  W = Eigen::Map<const Mat26>(&w_[0][0]);  // row-major, as the arrays
  Wdot = Eigen::Map<const Mat26>(&wd[0][0]);
  if (!p.any_general) return;
  // The muscles without the packed form: W from their lines, dW/dt = -H w from the Hessians of q.
  internal::general_jacobian_columns(muscles, t, W);
  const MuscleKinematics k = muscle_kinematics(muscles, Vec2(std::atan2(t.s1, t.c1), std::atan2(t.s2, t.c2)));
  for (int i = 0; i < 6; ++i)
    if (p.general[i]) Wdot.col(i) = -(k.q_hessian[i] * w);
}

MuscleKinematics muscle_kinematics(const MuscleArrangement& muscles, const Vec2& theta) {
  const Trig t(theta);
  MuscleKinematics k;
  for (int i = 0; i < 6; ++i) {
    const MuscleLine& m = muscles.lines()[i];
    const LineEval e = eval_line(m, t);
    const double q = e.r.norm();
    // Second derivatives of r: d/dphi of (-a sin + b cos) is -(a cos + b sin).
    const Vec2 s1 = -(m.a.col(kPhi1) * t.c1 + m.b.col(kPhi1) * t.s1);
    const Vec2 s2 = -(m.a.col(kPhi2) * t.c2 + m.b.col(kPhi2) * t.s2);
    const Vec2 s12 = -(m.a.col(kPhi12) * t.c12 + m.b.col(kPhi12) * t.s12);
    const Vec2 r11 = s1 + s12, r22 = s2 + s12;
    const Vec2& r12 = s12;
    const Vec2 dq(e.r.dot(e.r1) / q, e.r.dot(e.r2) / q);
    k.q[i] = q;
    k.W.col(i) = -dq;
    Mat2 H;
    H(0, 0) = (e.r1.dot(e.r1) + e.r.dot(r11)) / q - dq[0] * dq[0] / q;
    H(1, 1) = (e.r2.dot(e.r2) + e.r.dot(r22)) / q - dq[1] * dq[1] / q;
    H(0, 1) = H(1, 0) = (e.r1.dot(e.r2) + e.r.dot(r12)) / q - dq[0] * dq[1] / q;
    k.q_hessian[i] = H;
  }
  return k;
}

}  // namespace mskstab::model
