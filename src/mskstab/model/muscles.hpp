#pragma once
// Muscle arrangements (Table II and docs/model.md's attachment table), lengths q (4) and the muscle
// Jacobian W = -(dq/dtheta)^T (5), with the second derivatives of q for the potential's Hessian.
#include <array>
#include <cmath>
#include <optional>
#include <string>
#include <vector>

#include "mskstab/enum_names.hpp"
#include "mskstab/fields.hpp"
#include "mskstab/model/arm.hpp"
#include "mskstab/types.hpp"

namespace mskstab::model {

enum class Body { Base = 0, Link1 = 1, Link2 = 2 };

// A straight, massless muscle from a point on one body to a point on another (docs/model.md, "Muscles").
// Points are in the frame of their body: the base frame, or a link frame whose x axis runs along
// the link from its proximal joint.
struct MuscleAttachment {
  Body origin_body = Body::Base;
  Vec2 origin = Vec2::Zero();  // [m]
  Body insertion_body = Body::Link1;
  Vec2 insertion = Vec2::Zero();  // [m]
  template <class A>
  void describe(A& a) {
    a.choice("origin_body", origin_body, {"", {}, "body of the origin point"});
    a.numbers("origin", origin,
              Doc("m", closed(-kMaxLength, kMaxLength), "origin point in that body's frame").is_required());
    a.choice("insertion_body", insertion_body, {"", {}, "body of the insertion point"});
    a.numbers("insertion", insertion,
              Doc("m", closed(-kMaxLength, kMaxLength), "insertion point in that body's frame").is_required());
  }
};

// Canonical form of a muscle's line vector, shared by every arrangement:
//   r(theta) = c + sum_k (a_k cos(phi_k) + b_k sin(phi_k)),   phi = (theta1, theta2, theta1 + theta2),
// and q = |r|. Any attachment-point muscle has this form (written in the frame of the lower of its
// two bodies), and so has every printed expression of eq. (4).
struct MuscleLine {
  Vec2 c = Vec2::Zero();
  Eigen::Matrix<double, 2, 3> a = Eigen::Matrix<double, 2, 3>::Zero();
  Eigen::Matrix<double, 2, 3> b = Eigen::Matrix<double, 2, 3>::Zero();
};

// Fast form of the lengths, derived from MuscleArrangement::lines: for a line made of rotated
// vectors, r = c + sum_k R(phi_k) a_k, its squared length is exactly
//   q^2 = A + sum_k (B_k cos(phi_k) + C_k sin(phi_k)),
// so q and W cost a few flops per muscle (vectorised across the six). Lines without that form (the
// printed q5, which has a reflection) are flagged and take the general path.
struct PackedLines {
  alignas(32) double A[6];
  alignas(32) double B[3][6];  // [phi][muscle]
  alignas(32) double C[3][6];
  bool general[6];  // true: evaluate this muscle from its MuscleLine
  bool any_general = false;
};

// Table II parameters, per j = 1..4, in metres (the paper prints mm).
struct MuscleTable {
  std::array<double, 4> h{0.020, 0.020, 0.020, 0.020};
  std::array<double, 4> d{0.002, 0.002, 0.002, 0.002};
  std::array<double, 4> s{0.004, 0.004, 0.004, 0.004};
  std::array<double, 4> t{0.157, 0.157, 0.157, 0.157};
  std::array<double, 4> u{0.028, 0.028, 0.028, 0.028};
  std::array<double, 4> b{0.003, 0.003, 0.003, 0.003};
  template <class A>
  void describe(A& a) {
    const Rule nn = closed(0, kMaxLength);
    a.numbers("h", h, Doc("m", nn, "Table II h_j").one_number_sets_all());
    a.numbers("d", d, Doc("m", nn, "Table II d_j").one_number_sets_all());
    a.numbers("s", s, Doc("m", nn, "Table II s_j").one_number_sets_all());
    a.numbers("t", t, Doc("m", open_closed(0, kMaxLength), "Table II t_j").one_number_sets_all());
    a.numbers("u", u, Doc("m", nn, "Table II u_j").one_number_sets_all());
    a.numbers("b", b, Doc("m", nn, "Table II b_j").one_number_sets_all());
  }
};

class MuscleArrangement {
 public:
  MuscleArrangement() { set_lines({}); }
  MuscleArrangement(std::string name, const std::array<MuscleLine, 6>& lines,
                    std::optional<std::array<MuscleAttachment, 6>> attachments = std::nullopt)
      : name(std::move(name)), attachments(std::move(attachments)) {
    set_lines(lines);
  }

  std::string name;
  // The attachment points, where the arrangement is made of them (not for "paper-printed").
  std::optional<std::array<MuscleAttachment, 6>> attachments;

  const std::array<MuscleLine, 6>& lines() const { return lines_; }
  const PackedLines& packed() const { return packed_; }
  void set_lines(const std::array<MuscleLine, 6>& lines);

 private:
  std::array<MuscleLine, 6> lines_;
  PackedLines packed_;
};

// The attachment table of docs/model.md built from Table II (muscle 5 with the corrected sign of L1 C1).
std::array<MuscleAttachment, 6> default_attachments(const ArmParameters& arm, const MuscleTable& table = {});
MuscleArrangement default_arrangement(const ArmParameters& arm, const MuscleTable& table = {});
// Eq. (4) exactly as printed, including the printed -L1 C1 in q5 (docs/model.md, departure 1).
MuscleArrangement paper_printed_arrangement(const ArmParameters& arm, const MuscleTable& table = {});
// Any six straight muscles. Throws InputError when a muscle joins a body to itself.
MuscleArrangement arrangement_from_attachments(const std::string& name, const ArmParameters& arm,
                                               const std::array<MuscleAttachment, 6>& attachments);
MuscleLine line_from_attachment(const ArmParameters& arm, const MuscleAttachment& m, int index);

// q (4).
Vec6 muscle_lengths(const MuscleArrangement& muscles, const Trig& tr);
inline Vec6 muscle_lengths(const MuscleArrangement& m, const Vec2& theta) { return muscle_lengths(m, Trig(theta)); }
// W = -(dq/dtheta)^T (5), so that qdot = -W^T thetadot and tau = W alpha (6). (The simulator's
// right-hand side inlines the same arithmetic: model/internal/muscle_jacobian.hpp.)
Mat26 muscle_jacobian(const MuscleArrangement& muscles, const Trig& t);
inline Mat26 muscle_jacobian(const MuscleArrangement& m, const Vec2& theta) { return muscle_jacobian(m, Trig(theta)); }

// W (5) and its rate dW/dt = -(d/dt dq/dtheta)^T along thetadot = w, in one pass: the feedback
// history stores the factors of u_b (16) with their rates at every point. On the packed form
// (the formulas of the packed lengths, with the second derivatives it does not need), with
// Q = q^2 and s = -1/(2q), W_r = s Q_r and dW_r/dt = s (dQ_r/dt - Q_r dQ/dt / (2Q)), where the
// second derivatives of Q are Q_11 = -(u1 + u12), Q_22 = -(u2 + u12), Q_12 = -u12.
void muscle_jacobian_and_rate(const MuscleArrangement& muscles, const Trig& t, const Vec2& w, Mat26& W, Mat26& Wdot);

// q, W and the Hessians d^2 q_i / dtheta^2 at one configuration.
struct MuscleKinematics {
  Vec6 q;
  Mat26 W;
  std::array<Mat2, 6> q_hessian;
};
MuscleKinematics muscle_kinematics(const MuscleArrangement& muscles, const Vec2& theta);

}  // namespace mskstab::model

MSKSTAB_ENUM_NAMES(mskstab::model::Body, {mskstab::model::Body::Base, "base"}, {mskstab::model::Body::Link1, "link1"},
                   {mskstab::model::Body::Link2, "link2"});
