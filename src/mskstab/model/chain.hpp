#pragma once
// Any planar arm (issue 27, first part): an open chain of n hinge joints about one axis, its
// kinematics, the rigid-body dynamics (17) for n links, and muscles as paths through via points
// with their lengths q (4), Jacobian W = -(dq/dtheta)^T (5) and second derivatives. Written once,
// on a number type S: double, or Eigen's AutoDiffScalar for exact gradients.
//
// Frames. Body 0 is the base; link i (1..n) turns by theta_i relative to body i-1 about its
// proximal joint p_i, so its absolute angle is phi_i = theta_1 + ... + theta_i. A point r given in
// the frame of link b lies at P = p_b + R(phi_b) r; p_1 = 0 and p_{i+1} = p_i + R(phi_i) (L_i, 0).
// A point on the base is its own position. The derivatives all follow from one fact: turning
// joint l moves every point distal to it (on a body b >= l) by dP/dtheta_l = perp(P - p_l), with
// perp(v) = (-v_y, v_x), and leaves the others in place.
//
// Dynamics. M_jk = sum_{i >= max(j,k)} m_i (c_i - p_j).(c_i - p_k) + I_i, with c_i the centre of
// mass of link i (the kinetic energy of the links, each a point mass m_i at c_i plus its inertia
// I_i about it: T = 1/2 thetadot^T M thetadot). The velocity-product term C thetadot is
// sum_i m_i J_ci^T (dJ_ci/dt thetadot), the generalised force of the centres' accelerations with
// thetaddot = 0 (the angular accelerations of planar links vanish then): the recursive
// Newton-Euler algorithm without gravity, O(n^2) for the n <= kMaxJoints of interest. C itself, in
// Christoffel form (dM/dt - 2C skew-symmetric), from the closed form of dM/dtheta below.
//
// Muscles. A path P_0 (origin), P_1, ..., P_k (insertion) of points fixed on bodies; q is the sum
// of the segment lengths, dq/dtheta_l = sum_s u_s . (dP_{s+1}/dtheta_l - dP_s/dtheta_l) with u_s
// the unit vector of segment s, and the second derivatives follow from
// d^2 P / dtheta_l dtheta_r = -(P - p_{max(l, r)}) (both joints proximal to P's body).
#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>
#include <optional>
#include <vector>

#include <Eigen/Core>

#include "mskstab/fields.hpp"
#include "mskstab/model/arm.hpp"
#include "mskstab/types.hpp"

namespace mskstab::model {

// The sizes the chain supports: 1 to kMaxJoints joints, 1 to kMaxMuscles muscles. Its vectors and
// matrices are Eigen's dynamic sizes bounded by these (storage on the stack, sized at run time), so
// that a closed loop on any chain allocates nothing in its steps.
inline constexpr int kMaxJoints = 6;
inline constexpr int kMaxMuscles = 32;

class MuscleArrangement;  // model/muscles.hpp

// One link of the chain; link i lies between joint i and joint i + 1.
struct Link {
  double length = 0.3;         // joint i to joint i + 1 along the link's x axis [m], > 0
  double mass = 1.0;           // [kg], > 0
  Vec2 com = Vec2(0.15, 0.0);  // centre of mass in the link frame [m]
  double inertia = 0.01;       // about the centre of mass [kg m^2], > 0
  double viscosity = 0.0;      // of joint i [N m s/rad], >= 0
  // The keys of [[arm.links]] (an arm of your own); the rules are validate()'s.
  template <class A>
  void describe(A& a) {
    a.number("length", length,
             Doc("m", open_closed(0, kMaxLength), "joint to joint along the link's x axis").is_required());
    a.number("mass", mass, Doc("kg", closed(kMinMass, kMaxMass), "link mass").is_required());
    a.numbers("com", com,
              Doc("m", closed(-kMaxLength, kMaxLength), "centre of mass in the link's frame (x along the link)")
                  .is_required());
    a.number("inertia", inertia,
             Doc("kg m^2", closed(kMinInertia, kMaxInertia), "inertia about the centre of mass").is_required());
    a.number("viscosity", viscosity, {"N m s/rad", closed(0, kMaxViscosity), "viscosity of the link's joint"});
  }
};

// A point fixed on a body: body 0 is the base, body i link i (1..n); `point` in that body's frame.
struct BodyPoint {
  int body = 0;
  Vec2 point = Vec2::Zero();  // [m]
  template <class A>
  void describe(A& a) {
    a.integer("body", body, Doc("", closed(0, kMaxJoints), "0: the base, i: link i").is_required());
    a.numbers("point", point, Doc("m", closed(-kMaxLength, kMaxLength), "in that body's frame").is_required());
  }
};

// A circle fixed on a body (a cylinder about the joint axis) that a segment of the path wraps over
// when it would cut through it, on the side of `side` if given (as MuJoCo's sidesite: then it also
// wraps when the straight segment passes the circle on the other side, and there the path jumps to
// the other side of the circle: q is not continuous where that switch happens).
struct WrapCircle {
  std::size_t segment = 1;  // segment k runs from points[k] to points[k + 1], numbered from 1 like them
  int body = 0;
  Vec2 centre = Vec2::Zero();  // in the body's frame [m]
  double radius = 0.01;        // [m], > 0
  std::optional<Vec2> side;    // a point outside the circle, in the body's frame [m]
  template <class A>
  void describe(A& a) {
    a.integer("segment", segment,
              Doc("", at_least(1), "the segment it wraps: from points[segment] to the next point").is_required());
    a.integer("body", body, Doc("", closed(0, kMaxJoints), "0: the base, i: link i").is_required());
    a.numbers("centre", centre, Doc("m", closed(-kMaxLength, kMaxLength), "in that body's frame").is_required());
    a.number("radius", radius, Doc("m", open_closed(0, kMaxLength), "of the circle").is_required());
    a.optional_numbers("side", side,
                       Doc("m", closed(-kMaxLength, kMaxLength),
                           "a point outside the circle, in its body's frame: the side the path wraps on (MuJoCo's "
                           "sidesite); absent: it wraps only where the straight segment would cut it, the shorter way")
                           .with_example("[0.0, 0.05]"));
  }
};

// A muscle's path: origin, via points, insertion, straight between consecutive points or over a
// wrapping circle.
struct MusclePath {
  std::vector<BodyPoint> points;
  std::vector<WrapCircle> wraps;  // at most one a segment
  template <class A>
  void describe(A& a) {
    a.tables("points", points, "a point of the path, origin first and insertion last; via points between",
             [](auto& t, BodyPoint& p) { p.describe(t); });
    a.tables("wraps", wraps, "a circle (a cylinder about the joint axis) one segment wraps over",
             [](auto& t, WrapCircle& w) { w.describe(t); });
  }
};

struct Chain {
  std::vector<Link> links;
  BodyPoint end_point{-1, Vec2::Zero()};  // body -1: the tip of the last link, (L_n, 0) in its frame
  int joints() const { return static_cast<int>(links.size()); }
  // The end point as a point on the last link.
  BodyPoint effector() const {
    if (end_point.body >= 0) return end_point;
    return {joints(), Vec2(links.back().length, 0.0)};
  }
};

// Throws InputError naming the field (links[i].mass, muscles[k].points[j].body, ...) and its rule:
// 1 <= n <= kMaxJoints, positive lengths, masses and inertias; each muscle with at least two points
// on bodies 0..n, ordered proximal to distal (a via point on a body outside the muscle's span
// [origin body, insertion body] is refused), spanning at least one joint; no segment of zero length
// and no point inside one of its circles: exactly over every configuration where the two points lie
// on one body or on bodies one joint apart, at theta = 0 otherwise (a path that later crosses a
// circle it spans two joints away runs straight through it, as in MuJoCo).
void validate(const Chain& chain, const std::vector<MusclePath>& muscles);

// What validate() cannot rule out for points two or more joints apart, checked at one posture:
// throws InputError naming muscles[k].points[j] when a segment is shorter than kMinSegment there or
// a point lies inside a wrapping circle of its segment; `where` ends the message ("at the posture
// reaching scenario.x_d"). A zero-length segment has no direction: W is not defined there.
inline constexpr double kMinSegment = 1e-9;  // [m]
void require_paths_sound(const Chain& chain, const std::vector<MusclePath>& muscles,
                         const Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxJoints, 1>& theta,
                         const std::string& where);

// The paper's two-link arm (model/arm.hpp: Table I, centres of mass on the links' axes) as a chain,
// and its six muscles as straight paths between their attachment points. Throws InputError for an
// arrangement without attachment points ("paper-printed": its printed q5 is not a path).
Chain chain_of(const ArmParameters& arm);
std::vector<MusclePath> muscle_paths_of(const MuscleArrangement& muscles);

template <class S>
using VecX = Eigen::Matrix<S, Eigen::Dynamic, 1>;  // unbounded, for callers' own use
template <class S>
using MatX = Eigen::Matrix<S, Eigen::Dynamic, Eigen::Dynamic>;
template <class S>
using V2 = Eigen::Matrix<S, 2, 1>;
// Joint space (n), muscle space (m) and W (n x m), bounded as above.
template <class S>
using JointVector = Eigen::Matrix<S, Eigen::Dynamic, 1, 0, kMaxJoints, 1>;
template <class S>
using JointMatrix = Eigen::Matrix<S, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxJoints, kMaxJoints>;
template <class S>
using MuscleVector = Eigen::Matrix<S, Eigen::Dynamic, 1, 0, kMaxMuscles, 1>;
template <class S>
using MuscleJacobianMatrix = Eigen::Matrix<S, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxJoints, kMaxMuscles>;
template <class S>
using PointJacobian = Eigen::Matrix<S, 2, Eigen::Dynamic, 0, 2, kMaxJoints>;

template <class S>
V2<S> perp(const V2<S>& v) {
  return V2<S>(-v[1], v[0]);
}

// The chain's frames at theta: absolute angles (as sines and cosines) and the joint positions.
template <class S>
struct Frames {
  std::array<S, kMaxJoints> c, s;       // cos and sin of phi_i, i = 1..n (index i - 1)
  std::array<V2<S>, kMaxJoints> joint;  // p_i, i = 1..n (index i - 1)
  int n = 0;
  int joints() const { return n; }

  // P = p_b + R(phi_b) r, or r on the base.
  V2<S> position(const BodyPoint& b) const {
    if (b.body == 0) return b.point.cast<S>();
    const int i = b.body - 1;
    return joint[i] + V2<S>(c[i] * b.point[0] - s[i] * b.point[1], s[i] * b.point[0] + c[i] * b.point[1]);
  }
  // dP/dtheta (2 x n) of a point P on body b: column l (1-based) is perp(P - p_l) for l <= b.
  PointJacobian<S> point_jacobian(int body, const V2<S>& P) const {
    PointJacobian<S> Jp = PointJacobian<S>::Zero(2, joints());
    for (int l = 0; l < body; ++l) Jp.col(l) = perp<S>(P - joint[l]);
    return Jp;
  }
};

template <class Derived>
Frames<typename Derived::Scalar> frames(const Chain& chain, const Eigen::MatrixBase<Derived>& theta) {
  using S = typename Derived::Scalar;
  using std::cos, std::sin;
  const int n = chain.joints();
  eigen_assert(n <= kMaxJoints && theta.size() == n);
  Frames<S> f;
  f.n = n;
  S phi = S(0);
  V2<S> p = V2<S>::Zero();
  for (int i = 0; i < n; ++i) {
    phi = phi + theta[i];
    f.c[i] = cos(phi);
    f.s[i] = sin(phi);
    f.joint[i] = p;
    p = p + V2<S>(f.c[i], f.s[i]) * S(chain.links[i].length);
  }
  return f;
}

// The end point x (1) and its Jacobian J = dx/dtheta (2).
template <class S>
V2<S> end_point(const Chain& chain, const Frames<S>& f) {
  return f.position(chain.effector());
}
template <class S>
PointJacobian<S> jacobian(const Chain& chain, const Frames<S>& f) {
  const BodyPoint e = chain.effector();
  return f.point_jacobian(e.body, f.position(e));
}

// The centres of mass c_i, i = 1..n.
template <class S>
std::array<V2<S>, kMaxJoints> centres_of_mass(const Chain& chain, const Frames<S>& f) {
  std::array<V2<S>, kMaxJoints> c;
  for (int i = 0; i < chain.joints(); ++i) c[i] = f.position({i + 1, chain.links[i].com});
  return c;
}

// M(theta) (17): M_jk = sum_{i >= max(j,k)} m_i (c_i - p_j).(c_i - p_k) + I_i.
template <class S>
JointMatrix<S> mass_matrix(const Chain& chain, const Frames<S>& f) {
  const int n = chain.joints();
  const auto c = centres_of_mass(chain, f);
  JointMatrix<S> M = JointMatrix<S>::Zero(n, n);
  for (int i = 0; i < n; ++i) {
    const double m = chain.links[i].mass, I = chain.links[i].inertia;
    for (int j = 0; j <= i; ++j)
      for (int k = 0; k <= j; ++k) M(j, k) += S(m) * (c[i] - f.joint[j]).dot(c[i] - f.joint[k]) + S(I);
  }
  for (int j = 0; j < n; ++j)
    for (int k = j + 1; k < n; ++k) M(j, k) = M(k, j);
  return M;
}

// dM/dtheta_l for l = 1..n (index l - 1), from d(c_i - p_j)/dtheta_l = perp(c_i - p_{max(j,l)}) for
// l <= i (zero for l > i).
template <class S>
std::vector<JointMatrix<S>> mass_matrix_derivatives(const Chain& chain, const Frames<S>& f) {
  const int n = chain.joints();
  const auto c = centres_of_mass(chain, f);
  std::vector<JointMatrix<S>> dM(n, JointMatrix<S>::Zero(n, n));
  for (int i = 0; i < n; ++i) {
    const double m = chain.links[i].mass;
    for (int l = 0; l <= i; ++l)
      for (int j = 0; j <= i; ++j)
        for (int k = 0; k <= j; ++k) {
          const V2<S> dj = perp<S>(c[i] - f.joint[std::max(j, l)]), dk = perp<S>(c[i] - f.joint[std::max(k, l)]);
          dM[l](j, k) += S(m) * (dj.dot(c[i] - f.joint[k]) + (c[i] - f.joint[j]).dot(dk));
        }
  }
  for (auto& D : dM)
    for (int j = 0; j < n; ++j)
      for (int k = j + 1; k < n; ++k) D(j, k) = D(k, j);
  return dM;
}

// C(theta, thetadot) thetadot (17): sum_i m_i J_ci^T a_ci, with a_ci the acceleration of c_i at
// thetaddot = 0. Velocities first (v_P = sum_{l <= b} w_l perp(P - p_l), w_l the joint rate
// thetadot_l), then a_P = sum_{l <= b} w_l perp(v_P - v_{p_l}).
template <class S, class Dw>
JointVector<S> coriolis_term(const Chain& chain, const Frames<S>& f, const Eigen::MatrixBase<Dw>& w) {
  const int n = chain.joints();
  const auto c = centres_of_mass(chain, f);
  std::array<V2<S>, kMaxJoints> vj;  // velocities of the joints p_l
  for (int l = 0; l < n; ++l) {
    vj[l] = V2<S>::Zero();
    for (int k = 0; k < l; ++k) vj[l] += w[k] * perp<S>(f.joint[l] - f.joint[k]);
  }
  JointVector<S> h = JointVector<S>::Zero(n);
  for (int i = 0; i < n; ++i) {
    V2<S> v = V2<S>::Zero();
    for (int l = 0; l <= i; ++l) v += w[l] * perp<S>(c[i] - f.joint[l]);
    V2<S> a = V2<S>::Zero();
    for (int l = 0; l <= i; ++l) a += w[l] * perp<S>(v - vj[l]);
    const double m = chain.links[i].mass;
    for (int j = 0; j <= i; ++j) h[j] += S(m) * perp<S>(c[i] - f.joint[j]).dot(a);
  }
  return h;
}

// C(theta, thetadot) in Christoffel form: C_kj = sum_l Gamma_ljk w_l, Gamma_ljk = 1/2 (dM_kj/dtheta_l
// + dM_kl/dtheta_j - dM_lj/dtheta_k); C thetadot equals coriolis_term and dM/dt - 2C is skew.
template <class S, class Dw>
JointMatrix<S> coriolis_matrix(const Chain& chain, const Frames<S>& f, const Eigen::MatrixBase<Dw>& w) {
  const int n = chain.joints();
  const std::vector<JointMatrix<S>> dM = mass_matrix_derivatives(chain, f);
  JointMatrix<S> C = JointMatrix<S>::Zero(n, n);
  for (int k = 0; k < n; ++k)
    for (int j = 0; j < n; ++j)
      for (int l = 0; l < n; ++l) C(k, j) += S(0.5) * (dM[l](k, j) + dM[j](k, l) - dM[k](l, j)) * w[l];
  return C;
}

// D = diag(viscosities).
JointMatrix<double> damping_matrix(const Chain& chain);

// A muscle's length q (4), its gradient dq/dtheta (W = -(dq/dtheta)^T, (5)) and Hessian.
template <class S>
struct PathKinematics {
  S q;
  JointVector<S> gradient;  // dq/dtheta
  JointMatrix<S> hessian;   // d^2 q / dtheta^2 (0 x 0 when not asked for)
  int wrapped = 0;          // how many of its circles the path wraps over here
};

template <class S>
using M2 = Eigen::Matrix<S, 2, 2>;

// Adds to k a term h(v) of a muscle's length, v = P1 - P0 with P1 on body b1 and P0 on body b0,
// given the gradient g and the Hessian H of h at v: dq += Dv^T g, d^2 q += Dv^T H Dv + g . d^2 v.
// Without `Hessian`, H is not read and only the gradient is added.
template <bool Hessian, class S>
void add_length_term(PathKinematics<S>& k, const Frames<S>& f, const V2<S>& g, const M2<S>& H, int b1, const V2<S>& P1,
                     int b0, const V2<S>& P0) {
  const int n = f.joints();
  const PointJacobian<S> Dv = f.point_jacobian(b1, P1) - f.point_jacobian(b0, P0);
  k.gradient += Dv.transpose() * g;
  if constexpr (!Hessian) return;
  k.hessian += Dv.transpose() * (H * Dv);
  for (int l = 0; l < n; ++l)
    for (int r = 0; r < n; ++r) {
      const int j = std::max(l, r);  // d^2 P / dtheta_l dtheta_r = -(P - p_{max(l,r)}) for l, r < body
      S d2 = S(0);
      if (l < b1 && r < b1) d2 -= g.dot(P1 - f.joint[j]);
      if (l < b0 && r < b0) d2 += g.dot(P0 - f.joint[j]);
      k.hessian(l, r) += d2;
    }
}

// Whether and how the segment from A to B (a = A - C, b = B - C, relative to the circle's centre C)
// wraps over the circle of radius R, as MuJoCo 2.2 decides it (engine_util_misc.c, wrap_circle):
// the segment's point nearest to C lies inside the circle, or, with a side point sd (projected onto
// the circle), on the side away from it; of the two pairs of tangent points, the one nearer sd (or,
// without, the one with the shorter chord) whose tangents do not cross. `sgn` = +1 runs clockwise.
template <class S>
struct CircleWrap {
  bool active = false;
  int sgn = 1;
  S arc = S(0);  // the arc's length [m]
};

// Whether the segments p1-p2 and p3-p4 cross inside both. MuJoCo counts a meeting at the ends too;
// near tangency the two tangents then meet at the circle (ta = tb), MuJoCo takes that for a crossing
// and wraps the long way round (2.5 cm too long in a review's example): here a meeting within 1e-9
// of an end is not a crossing.
template <class S>
bool segments_cross(const V2<S>& p1, const V2<S>& p2, const V2<S>& p3, const V2<S>& p4) {
  const S det = (p4[1] - p3[1]) * (p2[0] - p1[0]) - (p4[0] - p3[0]) * (p2[1] - p1[1]);
  using std::abs;
  if (abs(det) < S(1e-15)) return false;
  const S a = ((p4[0] - p3[0]) * (p1[1] - p3[1]) - (p4[1] - p3[1]) * (p1[0] - p3[0])) / det;
  const S b = ((p2[0] - p1[0]) * (p1[1] - p3[1]) - (p2[1] - p1[1]) * (p1[0] - p3[0])) / det;
  const S lo(1e-9), hi(1 - 1e-9);
  return a > lo && a < hi && b > lo && b < hi;
}

template <class S>
CircleWrap<S> circle_wrap(const V2<S>& a, const V2<S>& b, const std::optional<V2<S>>& sd, double R) {
  using std::abs, std::atan2, std::sqrt;
  CircleWrap<S> w;
  const S la = a.squaredNorm(), lb = b.squaredNorm(), R2 = S(R * R);
  if (la < R2 || lb < R2) return w;  // an end inside the circle: straight
  const V2<S> dif = b - a;
  const S dd = dif.squaredNorm();
  if (dd < S(1e-15)) return w;
  S t = -dif.dot(a) / dd;
  t = t < S(0) ? S(0) : (t > S(1) ? S(1) : t);
  const V2<S> near = a + t * dif;
  if (near.squaredNorm() > R2 && (!sd || sd->dot(near) >= S(0))) return w;
  const S ka = sqrt(la - R2), kb = sqrt(lb - R2);
  V2<S> ta[2], tb[2];
  S good[2];
  for (int i = 0; i < 2; ++i) {
    const double sgn = i == 0 ? 1 : -1;
    ta[i] = V2<S>(a[0] * R2 + sgn * R * a[1] * ka, a[1] * R2 - sgn * R * a[0] * ka) / la;
    tb[i] = V2<S>(b[0] * R2 - sgn * R * b[1] * kb, b[1] * R2 + sgn * R * b[0] * kb) / lb;
    good[i] = sd ? (ta[i] + tb[i]).normalized().dot(*sd) : -(ta[i] - tb[i]).squaredNorm();
    if (segments_cross<S>(a, ta[i], b, tb[i])) good[i] = S(-10000);
  }
  const int i = good[0] > good[1] ? 0 : 1;
  if (segments_cross<S>(a, ta[i], b, tb[i])) return w;
  // The angle between the tangent points in [0, pi] (atan2, not MuJoCo's acos: accurate for small
  // angles and never NaN where the two points nearly meet), then the way round.
  const S cross = ta[i][1] * tb[i][0] - ta[i][0] * tb[i][1];
  S angle = atan2(abs(cross), ta[i].dot(tb[i]));
  if ((cross > S(0) && i == 1) || (cross < S(0) && i == 0)) angle = S(2 * std::numbers::pi) - angle;
  w.active = true;
  w.sgn = i == 0 ? 1 : -1;
  w.arc = S(R) * angle;
  return w;
}

// The wrapped length is h(a, sgn) + h(b, -sgn) + a constant multiple of 2 pi R, with
// h(p, sigma) = sqrt(|p|^2 - R^2) - R acos(R/|p|) + sigma R atan2(p_y, p_x) (the tangent's length
// and the arc's share of p; the frame's own angle cancels between a and b). Its gradient is the unit
// vector from the tangent point to p, (k p + sigma R perp(p)) / rho^2 with rho = |p| and
// k = sqrt(rho^2 - R^2), and its Hessian
//   (k / rho^2) I + (1 / (k rho) - 2 k / rho^3) p p^T / rho + sigma R (P / rho^2 - 2 perp(p) p^T / rho^4),
// P the matrix of perp.
template <bool Hessian = true, class S>
void tangent_term(const V2<S>& p, double sigma, double R, V2<S>& g, M2<S>& H) {
  using std::sqrt;
  const S rho2 = p.squaredNorm(), rho = sqrt(rho2), k = sqrt(rho2 - S(R * R));
  const V2<S> pp = perp<S>(p);
  g = (k * p + S(sigma * R) * pp) / rho2;
  if constexpr (!Hessian) return;
  M2<S> P;
  P << S(0), S(-1), S(1), S(0);
  H = (k / rho2) * M2<S>::Identity() + ((S(1) / (k * rho) - S(2) * k / (rho2 * rho)) / rho) * (p * p.transpose()) +
      S(sigma * R) * (P / rho2 - (S(2) / (rho2 * rho2)) * (pp * p.transpose()));
}

// With Hessian = false, q and its gradient only (what the closed loop's right-hand side needs).
template <class S, bool Hessian = true>
PathKinematics<S> path_kinematics(const MusclePath& path, const Frames<S>& f) {
  using std::sqrt;
  const int n = f.joints();
  PathKinematics<S> k{S(0), JointVector<S>::Zero(n), JointMatrix<S>::Zero(Hessian ? n : 0, Hessian ? n : 0), 0};
  for (std::size_t s = 0; s + 1 < path.points.size(); ++s) {
    const BodyPoint& a = path.points[s];
    const BodyPoint& b = path.points[s + 1];
    const V2<S> Pa = f.position(a), Pb = f.position(b);
    const WrapCircle* wrap = nullptr;
    for (const WrapCircle& w : path.wraps)
      if (w.segment == s + 1) wrap = &w;
    if (wrap) {
      const V2<S> C = f.position({wrap->body, wrap->centre});
      std::optional<V2<S>> sd;
      if (wrap->side) sd = (f.position({wrap->body, *wrap->side}) - C).normalized() * S(wrap->radius);
      const CircleWrap<S> w = circle_wrap<S>(Pa - C, Pb - C, sd, wrap->radius);
      if (w.active) {
        const double R = wrap->radius;
        k.q += sqrt((Pa - C).squaredNorm() - S(R * R)) + sqrt((Pb - C).squaredNorm() - S(R * R)) + w.arc;
        V2<S> g;
        M2<S> H;
        tangent_term<Hessian, S>(Pa - C, w.sgn, R, g, H);
        add_length_term<Hessian, S>(k, f, g, H, a.body, Pa, wrap->body, C);
        tangent_term<Hessian, S>(Pb - C, -w.sgn, R, g, H);
        add_length_term<Hessian, S>(k, f, g, H, b.body, Pb, wrap->body, C);
        ++k.wrapped;
        continue;
      }
    }
    // A straight segment: h(d) = |d|, gradient u = d / |d|, Hessian (I - u u^T) / |d|.
    const V2<S> d = Pb - Pa;
    const S len = sqrt(d.squaredNorm());
    const V2<S> u = d / len;
    k.q += len;
    M2<S> H;
    if constexpr (Hessian) H = (M2<S>::Identity() - u * u.transpose()) / len;
    add_length_term<Hessian, S>(k, f, u, H, b.body, Pb, a.body, Pa);
  }
  return k;
}

// q (m), W = -(dq/dtheta)^T (n x m) and the Hessians of q, for every muscle.
template <class S>
struct MusclePathsKinematics {
  MuscleVector<S> q;
  MuscleJacobianMatrix<S> W;
  std::vector<JointMatrix<S>> q_hessian;
};

// q (4) and W (5) alone, allocating nothing.
template <class S>
void muscle_lengths(const std::vector<MusclePath>& muscles, const Frames<S>& f, MuscleVector<S>& q,
                    MuscleJacobianMatrix<S>& W) {
  const int n = f.joints(), m = static_cast<int>(muscles.size());
  eigen_assert(m <= kMaxMuscles);
  q.resize(m);
  W.resize(n, m);
  for (int i = 0; i < m; ++i) {
    const PathKinematics<S> p = path_kinematics<S, false>(muscles[i], f);
    q[i] = p.q;
    W.col(i) = -p.gradient;  // (5)
  }
}

template <class S>
MusclePathsKinematics<S> muscle_paths_kinematics(const std::vector<MusclePath>& muscles, const Frames<S>& f) {
  const int n = f.joints(), m = static_cast<int>(muscles.size());
  MusclePathsKinematics<S> k{MuscleVector<S>(m), MuscleJacobianMatrix<S>(n, m), {}};
  k.q_hessian.reserve(m);
  for (int i = 0; i < m; ++i) {
    PathKinematics<S> p = path_kinematics(muscles[i], f);
    k.q[i] = p.q;
    k.W.col(i) = -p.gradient;  // (5)
    k.q_hessian.push_back(std::move(p.hessian));
  }
  return k;
}

// dW/dt along thetadot = w: column i is -(d^2 q_i / dtheta^2) w.
template <class S, class Dw>
MuscleJacobianMatrix<S> muscle_jacobian_rate(const MusclePathsKinematics<S>& k, const Eigen::MatrixBase<Dw>& w) {
  MuscleJacobianMatrix<S> Wdot(k.W.rows(), k.W.cols());
  for (int i = 0; i < static_cast<int>(k.q_hessian.size()); ++i) Wdot.col(i) = -(k.q_hessian[i] * w);
  return Wdot;
}

}  // namespace mskstab::model
