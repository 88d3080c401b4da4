#include "mskstab/model/muscles.hpp"

#include <cmath>

#include "mskstab/error.hpp"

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
      case Body::Base: r.c = p; break;
      case Body::Link1: r.a.col(kPhi1) = p; r.b.col(kPhi1) = perp; break;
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
  const Vec2 d1 = -m.a.col(kPhi1) * t.s1 + m.b.col(kPhi1) * t.c1;
  const Vec2 d2 = -m.a.col(kPhi2) * t.s2 + m.b.col(kPhi2) * t.c2;
  const Vec2 d12 = -m.a.col(kPhi12) * t.s12 + m.b.col(kPhi12) * t.c12;
  e.r1 = d1 + d12;
  e.r2 = d2 + d12;
  return e;
}

}  // namespace

Body parse_body(const std::string& name, const std::string& field) {
  if (name == "base") return Body::Base;
  if (name == "link1") return Body::Link1;
  if (name == "link2") return Body::Link2;
  throw InputError(fmt::format("Invalid muscles: {} = \"{}\"; it must be \"base\", \"link1\" or \"link2\".", field, name));
}

std::string to_string(Body body) {
  switch (body) {
    case Body::Base: return "base";
    case Body::Link1: return "link1";
    case Body::Link2: return "link2";
  }
  return "?";
}

void MuscleTable::validate() const {
  auto check = [](const std::array<double, 4>& v, const char* name, bool strictly_positive) {
    for (int j = 0; j < 4; ++j) {
      const bool ok = std::isfinite(v[j]) && (strictly_positive ? v[j] > 0 : v[j] >= 0);
      require(ok, "Invalid muscles: muscles.{}[{}] = {} m; it must be {} 0.", name, j + 1, v[j],
              strictly_positive ? ">" : ">=");
    }
  };
  check(h, "h", false);
  check(d, "d", false);
  check(s, "s", false);
  check(t, "t", true);
  check(u, "u", false);
  check(b, "b", false);
}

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
  require(m.origin_body != m.insertion_body,
          "Invalid muscles: muscle {} has origin_body = insertion_body = \"{}\"; a muscle must join two different bodies.",
          index + 1, to_string(m.origin_body));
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
  MuscleArrangement out;
  out.name = name;
  for (int i = 0; i < 6; ++i) out.lines[i] = line_from_attachment(arm, attachments[i], i);
  out.attachments = attachments;
  return out;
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
  out.lines[4] = q5;
  return out;
}

Vec6 muscle_lengths(const MuscleArrangement& muscles, const Trig& t) {
  Vec6 q;
  for (int i = 0; i < 6; ++i) q[i] = eval_line(muscles.lines[i], t).r.norm();  // (4)
  return q;
}

Mat26 muscle_jacobian(const MuscleArrangement& muscles, const Trig& t) {
  Mat26 W;
  for (int i = 0; i < 6; ++i) {
    const LineEval e = eval_line(muscles.lines[i], t);
    const double inv_q = 1.0 / e.r.norm();
    W(0, i) = -e.r.dot(e.r1) * inv_q;  // (5): W = -(dq/dtheta)^T
    W(1, i) = -e.r.dot(e.r2) * inv_q;
  }
  return W;
}

MuscleKinematics muscle_kinematics(const MuscleArrangement& muscles, const Vec2& theta) {
  const Trig t(theta);
  MuscleKinematics k;
  for (int i = 0; i < 6; ++i) {
    const MuscleLine& m = muscles.lines[i];
    const LineEval e = eval_line(m, t);
    const double q = e.r.norm();
    // Second derivatives of r: d/dphi of (-a sin + b cos) is -(a cos + b sin).
    const Vec2 s1 = -(m.a.col(kPhi1) * t.c1 + m.b.col(kPhi1) * t.s1);
    const Vec2 s2 = -(m.a.col(kPhi2) * t.c2 + m.b.col(kPhi2) * t.s2);
    const Vec2 s12 = -(m.a.col(kPhi12) * t.c12 + m.b.col(kPhi12) * t.s12);
    const Vec2 r11 = s1 + s12, r22 = s2 + s12, r12 = s12;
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
