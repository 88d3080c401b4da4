#include "mskstab/simulation/batch_simulator.hpp"

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <cstring>
#include <limits>
#include <optional>

#include "mskstab/control/feedback_formulas.hpp"
#include "mskstab/error.hpp"
#include "mskstab/internal/dde_solver.hpp"
#include "mskstab/model/internal/sincos.hpp"
#include "mskstab/simulation/internal/arm_rhs.hpp"
#include "mskstab/simulation/internal/run.hpp"

namespace mskstab::simulation {

// Where the lanes run. The arm's formulas are one source for a lane and for a run alone
// (model/two_link_formulas.hpp, control/feedback_formulas.hpp, arm_rhs.hpp, HermiteWeights); the
// lanes' dopri5 step repeats Boost.Odeint's order of operations. Their bitwise equality is tested
// in the baseline x86-64 build (SSE2, no FMA, no contraction) only, so that a build that
// vectorises otherwise (AVX or FMA, as -march=native gives, or another architecture) runs one by
// one. And the lanes pay only where the loop is compiled for AVX-512 or AVX2 (GCC's
// target_clones, x86-64): on SSE2 alone eight lanes are slower than one by one. Elsewhere every run
// goes one by one through Simulator::run.
#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__) && defined(EIGEN_VECTORIZE_SSE2) && \
    !defined(EIGEN_VECTORIZE_AVX) && !defined(EIGEN_VECTORIZE_FMA)
#if defined(__SANITIZE_THREAD__)
// ThreadSanitizer instruments the clones' load-time resolvers, which run before its runtime is up
// (the program crashes in the dynamic loader): under TSan the lanes run on the baseline ISA alone.
#define MSKSTAB_LANE_CLONES
#else
#define MSKSTAB_LANE_CLONES __attribute__((target_clones("avx512f", "avx2", "default")))
#endif
constexpr bool kLanesAvailable = true;
#else
#define MSKSTAB_LANE_CLONES
constexpr bool kLanesAvailable = false;
#endif

namespace {

// Eight packed doubles (GCC/Clang vector extensions), one run per lane, and their bits.
using Lanes8 = double __attribute__((vector_size(64)));
using LaneBits8 = std::uint64_t __attribute__((vector_size(64)));

// sin and cos of theta1 and theta2 in every lane, as model::Trig computes them: model::sincos2's
// algorithm, and the C library for both angles of a lane where either is huge, infinite or NaN.
[[gnu::always_inline]] inline void lane_sincos2(const Lanes8& th1, const Lanes8& th2, Lanes8& s1, Lanes8& c1,
                                                Lanes8& s2, Lanes8& c2) {
  model::detail::sincos_medium<Lanes8, LaneBits8>(th1, s1, c1);
  model::detail::sincos_medium<Lanes8, LaneBits8>(th2, s2, c2);
  for (int l = 0; l < 8; ++l)
    if (!(std::abs(th1[l]) <= model::detail::kMediumRange && std::abs(th2[l]) <= model::detail::kMediumRange))
        [[unlikely]] {
      s1[l] = std::sin(th1[l]), c1[l] = std::cos(th1[l]);
      s2[l] = std::sin(th2[l]), c2[l] = std::cos(th2[l]);
    }
}

constexpr int L = BatchSimulator::kLanes;
using V = Lanes8;
static_assert(sizeof(V) == L * sizeof(double));
using VState = std::array<V, 4>;

// Boost.Odeint's runge_kutta_dopri5 tableau, each coefficient computed as it computes it.
namespace tableau {
constexpr double a2 = 1.0 / 5, a3 = 3.0 / 10, a4 = 4.0 / 5, a5 = 8.0 / 9;
constexpr double b21 = 1.0 / 5;
constexpr double b31 = 3.0 / 40, b32 = 9.0 / 40;
constexpr double b41 = 44.0 / 45, b42 = -56.0 / 15, b43 = 32.0 / 9;
constexpr double b51 = 19372.0 / 6561, b52 = -25360.0 / 2187, b53 = 64448.0 / 6561, b54 = -212.0 / 729;
constexpr double b61 = 9017.0 / 3168, b62 = -355.0 / 33, b63 = 46732.0 / 5247, b64 = 49.0 / 176, b65 = -5103.0 / 18656;
constexpr double c1 = 35.0 / 384, c3 = 500.0 / 1113, c4 = 125.0 / 192, c5 = -2187.0 / 6784, c6 = 11.0 / 84;
constexpr double dc1 = c1 - 5179.0 / 57600, dc3 = c3 - 7571.0 / 16695, dc4 = c4 - 393.0 / 640,
                 dc5 = c5 - -92097.0 / 339200, dc6 = c6 - 187.0 / 2100, dc7 = -1.0 / 40;
}  // namespace tableau

bool same_arm(const ArmRhsConstants& a, const ArmRhsConstants& b) {
  const auto eq = [](const double* x, const double* y, int n) { return std::equal(x, x + n, y); };
  return a.L1 == b.L1 && a.L2 == b.L2 && a.k == b.k && a.two_k == b.two_k && a.m22 == b.m22 && a.m11_0 == b.m11_0 &&
         a.D1 == b.D1 && a.D2 == b.D2 && eq(a.A, b.A, 6) && eq(&a.B[0][0], &b.B[0][0], 18) &&
         eq(&a.C[0][0], &b.C[0][0], 18);
}

}  // namespace

// One run per lane: the state of detail::DdeIntegrator (dopri5) and of Simulator::run.
struct BatchSimulator::LaneSet {
  struct Lane {
    int index = 0;  // its lane
    const Scenario* s = nullptr;
    Outcome* out = nullptr;  // where the outcome goes; null: the lane is idle
    History<4> history;
    FeedbackHistory feedback_history;
    std::optional<ClosedLoop> loop;
    std::vector<internal::PointRecord> records;
    std::vector<double> frames, breakpoints, mid_error;
    internal::PointKinematics kinematics;
    DdeOptions dde;
    std::size_t segment = 0;  // breakpoints[segment] ends the segment being integrated
    double t = 0, dt = 0;     // time and the step to try next
    ArmState y{}, dydt{};
    LoopOutputs last;  // what the lane's last evaluation applied
    // This attempt: the step h, whether it ends the segment, and where it ends.
    double h = 0, t_new = 0;
    bool last_in_segment = false;
    // The controller, for the lanes' own evaluation of ClosedLoop::tension: u_f, the clamp's
    // bounds (-inf, +inf without the clamp) and, for a delayed feedback from the ideal camera
    // (interpolated), its delay.
    double vd[6] = {}, lo = 0, hi = 0, delay = 0;
    bool interpolated = false;
    double kp[2] = {}, kv[2] = {}, xd[2] = {};
    // The feedback history's entry for this attempt's new point, computed across the lanes, and
    // whether its interval's midpoint is within the tolerance (evaluate_entries()).
    bool entry_ready = false, entry_ok = false;
    ClosedLoop::FeedbackPoint entry{};
  };

  // evaluate_lanes' inputs, written lane by lane and read as vectors. Kept between calls, so that
  // a lane that does not write them holds finite numbers of an earlier call (never a subnormal
  // of uninitialised memory), without clearing them at every call.
  struct Scratch {
    alignas(64) double scalar_alpha[6][L] = {};
    alignas(64) double td[L] = {}, vd[6][L] = {}, lo[L] = {}, hi[L] = {};
    alignas(64) double ts[2][L] = {}, vs[2][4][L] = {};   // state interval: ends; [thetadot1, 2][ya, fa, yb, fb]
    alignas(64) double tf[2][L] = {}, vf[18][4][L] = {};  // feedback interval
    alignas(64) std::int64_t vector_lane[L] = {};
    // The intervals (history indices) whose ends ts, vs and tf, vf hold; kNone: none.
    static constexpr std::size_t kNone = std::size_t(-1);
    std::size_t copied_state[L], copied_feedback[L];
    Scratch() { forget(); }
    void forget() {
      for (int l = 0; l < L; ++l) copied_state[l] = copied_feedback[l] = kNone;
    }
  } scratch;
  // Each lane's tolerances (dopri5's), for the error checks.
  struct Tolerances {
    alignas(64) double abs[L] = {}, rel[L] = {};
  } tol;
  // evaluate_entries' inputs, as Scratch.
  struct EntryScratch {
    alignas(64) double at[L] = {}, ay[18][L] = {}, af[18][L] = {};
    alignas(64) double kp[2][L] = {}, kv[2][L] = {}, xd[2][L] = {};
  } entry_scratch;
  LaneSet() {
    for (int l = 0; l < L; ++l) lane[l].index = l;
  }
  std::optional<ArmRhsConstants> rhs;  // the arm of the runs in the lanes
  ArmRhsCoefficients<V> rhs_lanes;     // its coefficients broadcast
  std::array<Lane, L> lane;

  // --- the steps of detail::DdeIntegrator, for one lane ---------------------------------------

  void evaluate(Lane& ln) {
    ++ln.out->stats.rhs_calls;
    ln.loop->evaluate(ln.y, ln.dydt, ln.t, &ln.last);
  }
  // The point (t, y, y') into the histories; with the entry the lanes computed for it, if any.
  void store(Lane& ln, bool entry_computed = false) {
    ln.history.push(ln.t, ln.y, ln.dydt);
    if (!entry_computed)
      ln.loop->store_point(ln.t, ln.y, ln.dydt);
    else if (ln.loop->takes_point())
      ln.loop->store_entry(ln.entry, ln.entry_ok);
    ln.records.push_back(internal::record_of(ln.last));
  }
  // The stop is not polled here: observe() runs inside attempt(), whose ISA clones an exception
  // must not leave (GCC's target_clones functions end the process on one: std::terminate). run()
  // polls it between attempts instead.
  bool observe(Lane& ln) {
    static const StopToken kNever;
    if (internal::point_is_sound(ln.t, ln.y, std::span(ln.y).subspan(2), ln.records.size(),
                                 ln.s->options.max_joint_speed, ln.out->reason, kNever))
      return true;
    ln.out->stats.stop = DdeStop::ObserverStopped;
    return false;
  }
  // Simulator::run up to the first step. False: the run already ended.
  bool start(Lane& ln, const Scenario& s, Outcome& out) {
    ln.s = &s;
    ln.out = &out;
    out = Outcome{};
    scratch.copied_state[ln.index] = scratch.copied_feedback[ln.index] = Scratch::kNone;
    ln.loop.emplace(s.model, s.controller, ln.history, ln.feedback_history);
    const control::Controller& c = s.controller;
    for (int i = 0; i < 6; ++i) ln.vd[i] = c.v_d[i];
    const control::ClampBounds bounds = control::clamp_bounds(c);
    ln.lo = bounds.lo, ln.hi = bounds.hi;
    ln.delay = c.delay;
    ln.interpolated = ln.loop->interpolated_feedback();
    for (int i = 0; i < 2; ++i) ln.kp[i] = c.kp[i], ln.kv[i] = c.kv[i], ln.xd[i] = c.x_d[i];
    ln.dde = internal::prepare_run(s, *ln.loop, ln.frames, ln.breakpoints);
    tol.abs[ln.index] = ln.dde.abs_tol, tol.rel[ln.index] = ln.dde.rel_tol;
    ln.records.clear();
    ln.dt = ln.dde.initial_step;
    ln.y = {s.theta0[0], s.theta0[1], 0.0, 0.0};
    ln.t = 0.0;
    ln.segment = 0;
    ln.history.reset(ln.t, ln.y);
    ln.loop->begin_segment(ln.t);
    evaluate(ln);
    store(ln);
    return observe(ln);
  }
  // Ends the lane's run: its outcome measures, as Simulator::run takes them (defined below).
  void finish(Lane& ln);
  // Past the segments the lane has finished (a breakpoint: the system's held inputs may change,
  // y' is evaluated afresh and, where it jumps, the point stored twice), then this attempt's step.
  // False: the run is complete.
  bool prepare(Lane& ln) {
    while (!(ln.t < ln.breakpoints[ln.segment])) {
      if (ln.segment + 1 == ln.breakpoints.size()) return false;
      ln.loop->begin_segment(ln.t);
      evaluate(ln);
      if (ln.dydt != ln.history.points().back().f) store(ln);
      ++ln.segment;
    }
    const double segment_end = ln.breakpoints[ln.segment];
    ln.dt = std::min(ln.dt, ln.dde.max_step);
    ln.last_in_segment = ln.dt >= segment_end - ln.t;
    ln.h = ln.last_in_segment ? segment_end - ln.t : ln.dt;
    ln.t_new = ln.last_in_segment ? segment_end : ln.t + ln.h;
    return true;
  }
  // A rejected attempt; false when the next step would fall below the least step.
  bool reject(Lane& ln, double dt) {
    ++ln.out->stats.rejected;
    ln.dt = dt;
    if (!(ln.dt >= ln.dde.min_step)) {
      ln.out->stats.stop = DdeStop::StepTooSmall;
      return false;
    }
    return true;
  }
  // The outcome of this attempt for one lane: Boost's controlled try_step (default_error_checker,
  // default_step_adjuster) and then detail::DdeIntegrator's interpolation check and acceptance.
  // False: the run ended.
  // `err_part` and `check_part` hold, per component, the step's error estimate and the
  // interpolant's error in units of the tolerance (computed across the lanes, see attempt()).
  bool decide(Lane& ln, int l, const VState& y_new, const VState& dydt_new, const double (&err_part)[4][L],
              const double (&check_part)[4][L]) {
    double err = 0;  // default_error_checker: the largest component
    for (int i = 0; i < 4; ++i) err = std::max(err, std::abs(err_part[i][l]));  // norm_inf
    if (err > 1.0) return reject(ln, ln.h * std::max(9.0 / 10 * std::pow(err, -1.0 / 3), 1.0 / 5));
    double h_next = ln.h;
    if (err < 0.5) h_next *= 9.0 / 10 * std::pow(std::max(std::pow(5.0, -5.0), err), -1.0 / 5);
    double check = 0;  // detail::DdeIntegrator::interpolation_error
    for (int i = 0; i < 4; ++i) check = std::max(check, check_part[i][l]);
    if (check > 1.0) return reject(ln, (ln.t_new - ln.t) * std::max(0.2, detail::step_factor(check)));
    const double t_prev = ln.t;
    ln.y = {y_new[0][l], y_new[1][l], y_new[2][l], y_new[3][l]};
    ln.dydt = {dydt_new[0][l], dydt_new[1][l], dydt_new[2][l], dydt_new[3][l]};
    ln.t = ln.t_new;
    ln.dt = ln.last_in_segment ? std::max(ln.dt, h_next) : h_next;
    ln.dt = std::min(ln.dt, (ln.t_new - t_prev) * std::min(5.0, detail::step_factor(std::max(check, 1e-10))));
    store(ln, ln.entry_ready);
    ++ln.out->stats.accepted;
    if (!observe(ln)) return false;
    if (ln.out->stats.accepted >= ln.dde.max_steps) {
      ln.out->stats.stop = DdeStop::TooManySteps;
      return false;
    }
    return true;
  }
};

// --- the lanes together ----------------------------------------------------------------------

namespace {

using LaneSet = BatchSimulator::LaneSet;

// Every function below is inlined into the ISA clones of attempt(): GCC does not inline a function
// of the baseline ISA into a clone by itself, and a call would pass packed doubles through the
// baseline's ABI.

using LaneHermite = HermiteWeights<V>;  // History::hermite's weights

// |v| in every lane, as std::abs: the sign bit cleared.
[[gnu::always_inline]] inline V vabs(const V& v) {
  return std::bit_cast<V>(std::bit_cast<LaneBits8>(v) & std::uint64_t{0x7fffffffffffffff});
}

// Eight values written lane by lane, as one vector.
template <class W = V, class T>
[[gnu::always_inline]] inline W load(const T& lanes) {
  static_assert(sizeof(T) == sizeof(W));
  W v;
  std::memcpy(&v, &lanes, sizeof v);
  return v;
}

// k = f(x, t) in every lane (ClosedLoop::evaluate); `record`: keep what each lane applied. Inlined
// into each ISA's clone of attempt().
//
// The tension of a lane whose delayed time lies inside its histories (the usual case for the
// ideal camera) is computed here, across the lanes: the Hermite interpolation of the delayed
// velocity and of the factors a, B of u_b = a + B thetadot (ClosedLoop::feedback), alpha = u_f +
// u_b, and the clamp, with the operations of ClosedLoop::tension. Every other lane (no feedback,
// a camera, no delay, a delayed time at or before the start) calls ClosedLoop::tension itself.
[[gnu::always_inline]] inline void evaluate_lanes(LaneSet& b, const VState& x, const V& t, VState& k, bool record,
                                                  V (*sincos)[4] = nullptr) {
  LaneSet::Scratch& z = b.scratch;
  auto& [scalar_alpha, td, vd, lo, hi, ts, vs, tf, vf, vector_lane, copied_state, copied_feedback] = z;
  for (int l = 0; l < L; ++l) {
    LaneSet::Lane& ln = b.lane[l];
    vector_lane[l] = 0;
    if (!ln.out) continue;
    ++ln.out->stats.rhs_calls;
    const double d = t[l] - ln.delay;
    const auto& P = ln.history.points();
    const auto& F = ln.feedback_history.points();
    if (ln.interpolated && d > ln.history.t0() && !P.empty() && d < P.back().t && d > ln.feedback_history.t0() &&
        !F.empty() && d < F.back().t) {
      vector_lane[l] = -1;
      td[l] = d;
      for (int i = 0; i < 6; ++i) vd[i][l] = ln.vd[i];
      lo[l] = ln.lo, hi[l] = ln.hi;
      // The intervals' ends, copied only when the delayed time has moved to another interval
      // (stored points never change; a new run clears the lane's copies).
      const std::size_t ks = ln.history.locate(d), kf = ln.feedback_history.locate(d);
      if (ks != z.copied_state[l]) {
        const HistoryPoint<4>& pa = P[ks];
        const HistoryPoint<4>& pb = P[ks + 1];
        ts[0][l] = pa.t, ts[1][l] = pb.t;
        for (int i = 0; i < 2; ++i)
          vs[i][0][l] = pa.y[2 + i], vs[i][1][l] = pa.f[2 + i], vs[i][2][l] = pb.y[2 + i], vs[i][3][l] = pb.f[2 + i];
        z.copied_state[l] = ks;
      }
      if (kf != z.copied_feedback[l]) {
        const HistoryPoint<kFeedbackHistoryWidth>& fa = F[kf];
        const HistoryPoint<kFeedbackHistoryWidth>& fb = F[kf + 1];
        tf[0][l] = fa.t, tf[1][l] = fb.t;
        for (int i = 0; i < 18; ++i)
          vf[i][0][l] = fa.y[i], vf[i][1][l] = fa.f[i], vf[i][2][l] = fb.y[i], vf[i][3][l] = fb.f[i];
        z.copied_feedback[l] = kf;
      }
      continue;
    }
    const Vec6 al = ln.loop->tension(t[l], ArmState{x[0][l], x[1][l], x[2][l], x[3][l]}, record ? &ln.last : nullptr);
    for (int i = 0; i < 6; ++i) scalar_alpha[i][l] = al[i];
  }
  // History::eval of the delayed velocity and of a, B; u_b = a + B thetadot_d (16).
  const V tdv = load(td);
  const LaneHermite ws(load(ts[0]), load(ts[1]), tdv), wf(load(tf[0]), load(tf[1]), tdv);
  V w[2], f[18];
  for (int i = 0; i < 2; ++i) w[i] = ws(load(vs[i][0]), load(vs[i][1]), load(vs[i][2]), load(vs[i][3]));
  for (int i = 0; i < 18; ++i) f[i] = wf(load(vf[i][0]), load(vf[i][1]), load(vf[i][2]), load(vf[i][3]));
  const auto vector = load<LaneBits8>(vector_lane) != 0;
  const V lov = load(lo), hiv = load(hi);
  V alpha[6], ub[6];
  alignas(64) double demanded[6][L], applied[6][L];
  control::formulas::split_feedback(f, w[0], w[1], ub);
  for (int i = 0; i < 6; ++i) {
    const V a = load(vd[i]) + ub[i];                    // u_f + u_b (11)
    const V c = control::formulas::clamp(a, lov, hiv);  // control::apply_clamp
    alpha[i] = vector ? c : load(scalar_alpha[i]);
    if (record) {
      std::memcpy(demanded[i], &a, sizeof a);
      std::memcpy(applied[i], &c, sizeof c);
    }
  }
  if (record)
    for (int l = 0; l < L; ++l) {
      LaneSet::Lane& ln = b.lane[l];
      if (!ln.out || !vector_lane[l]) continue;
      ln.last.clamped = false;
      for (int i = 0; i < 6; ++i) {
        ln.last.demanded[i] = demanded[i][l];
        ln.last.applied[i] = applied[i][l];
        ln.last.clamped = ln.last.clamped || demanded[i][l] < lo[l] || demanded[i][l] > hi[l];
      }
    }
  V s1, c1, s2, c2;
  lane_sincos2(x[0], x[1], s1, c1, s2, c2);
  arm_rhs<V>(b.rhs_lanes, s1, c1, s2, c2, x.data(), alpha, k.data());
  if (sincos) (*sincos)[0] = s1, (*sincos)[1] = c1, (*sincos)[2] = s2, (*sincos)[3] = c2;
}

// --- The feedback history across the lanes ------------------------------------------------------
// What ClosedLoop::store_point computes at each accepted point, for every lane at once: the entry
// (feedback_history_entry: a, B of u_b = a + B thetadot (16) and their rates) and the first check
// of its interval (ClosedLoop::refine at depth 0), by the formulas the scalar path runs
// (model/two_link_formulas.hpp, control/feedback_formulas.hpp) on packed doubles.

using LaneTrig = model::formulas::AngleTrig<V>;

[[gnu::always_inline]] inline LaneTrig lane_trig(const V& th1, const V& th2) {
  V s1, c1, s2, c2;
  lane_sincos2(th1, th2, s1, c1, s2, c2);
  return LaneTrig(s1, c1, s2, c2);
}

// Sines, cosines, J (2) and the end point (1).
struct LaneKinematics {
  LaneTrig t;
  V J[2][2], x[2];
  [[gnu::always_inline]] LaneKinematics(const ArmRhsCoefficients<V>& p, const LaneTrig& trig) : t(trig) {
    model::formulas::jacobian(p.L1, p.L2, t, J);
    model::formulas::end_point(p.L1, p.L2, t, x);
  }
  // xdot = J thetadot
  [[gnu::always_inline]] void velocity(const V& w0, const V& w1, V (&xdot)[2]) const {
    xdot[0] = J[0][0] * w0 + J[0][1] * w1, xdot[1] = J[1][0] * w0 + J[1][1] * w1;
  }
};

// internal::point_kinematics, eight points at a time (the points are the lanes here): x, xdot = J
// thetadot and |x - x_d| as model::end_point, model::jacobian and Eigen's norm compute them.
MSKSTAB_LANE_CLONES void lane_point_kinematics(const ArmRhsCoefficients<V>& p, const History<4>& history,
                                               const Vec2& x_d, internal::PointKinematics& k) {
  const auto& pts = history.points();
  const std::size_t n = pts.size();
  k.resize(n);
  alignas(64) double y[4][L], out[5][L];
  for (std::size_t b = 0; b < n; b += L) {
    const std::size_t m = std::min<std::size_t>(L, n - b);
    for (std::size_t l = 0; l < std::size_t(L); ++l)  // the last point repeated past the end
      for (int i = 0; i < 4; ++i) y[i][l] = pts[b + std::min(l, m - 1)].y[i];
    const LaneKinematics kin(p, lane_trig(load(y[0]), load(y[1])));
    V xdot[2];
    kin.velocity(load(y[2]), load(y[3]), xdot);
    const V d0 = kin.x[0] - x_d[0], d1 = kin.x[1] - x_d[1];
    const V v[5] = {kin.x[0], kin.x[1], xdot[0], xdot[1], d0 * d0 + d1 * d1};
    for (int i = 0; i < 5; ++i) std::memcpy(out[i], &v[i], sizeof v[i]);
    for (std::size_t l = 0; l < m; ++l) {
      k.x[b + l] = Vec2(out[0][l], out[1][l]);
      k.xdot[b + l] = Vec2(out[2][l], out[3][l]);
      k.error[b + l] = std::sqrt(out[4][l]);
    }
  }
}

}  // namespace

void BatchSimulator::LaneSet::finish(Lane& ln) {
  Outcome& out = *ln.out;
  out.stats.t_end = ln.t;
  lane_point_kinematics(rhs_lanes, ln.history, ln.s->controller.x_d, ln.kinematics);
  internal::measure_outcome(*ln.s, ln.history, ln.records, ln.kinematics, out, ln.mid_error);
  ln.out = nullptr;
}

namespace {

// The lanes' gains and targets.
struct LaneGains {
  V kp[2], kv[2], xd[2];
};

// feedback_history_entry at y: value = (a, B column-major), rate = their rates.
[[gnu::always_inline]] inline void lane_feedback_entry(const ArmRhsCoefficients<V>& p, const LaneGains& g,
                                                       const VState& y, const LaneTrig& trig, V (&value)[18],
                                                       V (&rate)[18]) {
  const LaneKinematics k(p, trig);
  const V w0 = y[2], w1 = y[3];
  V Jd[2][2], W[2][6], Wd[2][6], xdot[2];
  model::formulas::jacobian_rate(p.L1, p.L2, k.t, w0, w1, Jd);
  model::formulas::packed_muscle_jacobian(p, k.t, w0, w1, W, Wd);
  k.velocity(w0, w1, xdot);
  const V x_error[2] = {k.x[0] - g.xd[0], k.x[1] - g.xd[1]};
  control::formulas::feedback_split(W, Wd, k.J, Jd, x_error, xdot, g.kp, g.kv, value, rate);
}

// feedback_of_state: u_b (16) of the state y.
[[gnu::always_inline]] inline void lane_feedback_of_state(const ArmRhsCoefficients<V>& p, const LaneGains& g,
                                                          const VState& y, V (&ub)[6]) {
  const LaneKinematics k(p, lane_trig(y[0], y[1]));
  V xdot[2], f[2], W[2][6];
  k.velocity(y[2], y[3], xdot);
  control::formulas::feedback_force(g.kp, g.kv, g.xd, k.x, xdot, f);
  model::formulas::packed_muscle_jacobian(p, k.t, y[2], y[3], W);
  control::formulas::feedback_tension(W, k.J, f, ub);
}

// The entry at each lane's new point (t_new, y_new) and the check of its interval's midpoint, for
// the lanes with a feedback history (ClosedLoop::takes_point decides, when storing, whether the
// point gets its entry).
[[gnu::always_inline]] inline void evaluate_entries(LaneSet& b, const VState& y, const VState& dydt, const V& t,
                                                    const V& t_new, const VState& y_new, const VState& dydt_new,
                                                    const V (&sincos_new)[4]) {
  auto& z = b.entry_scratch;
  bool any = false;
  for (int l = 0; l < L; ++l) {
    LaneSet::Lane& ln = b.lane[l];
    ln.entry_ready = ln.out && ln.interpolated && ln.feedback_history.size() > 0;
    if (!ln.entry_ready) continue;
    any = true;
    const ClosedLoop::FeedbackPoint& a = ln.feedback_history.points().back();
    z.at[l] = a.t;
    for (int i = 0; i < 18; ++i) z.ay[i][l] = a.y[i], z.af[i][l] = a.f[i];
    for (int i = 0; i < 2; ++i) z.kp[i][l] = ln.kp[i], z.kv[i][l] = ln.kv[i], z.xd[i][l] = ln.xd[i];
  }
  if (!any) return;
  LaneGains g;
  for (int i = 0; i < 2; ++i) g.kp[i] = load(z.kp[i]), g.kv[i] = load(z.kv[i]), g.xd[i] = load(z.xd[i]);
  V value[18], rate[18];
  lane_feedback_entry(b.rhs_lanes, g, y_new, LaneTrig(sincos_new[0], sincos_new[1], sincos_new[2], sincos_new[3]),
                      value, rate);
  // refine(p[n - 2], p[n - 1], the last entry, the new entry) at depth 0
  const V at = load(z.at), t_mid = 0.5 * (at + t_new);
  const LaneHermite ws(t, t_new, t_mid), wf(at, t_new, t_mid);
  VState y_mid;
  for (int i = 0; i < 4; ++i) y_mid[i] = ws(y[i], dydt[i], y_new[i], dydt_new[i]);
  V fm[18], exact[6];
  for (int i = 0; i < 18; ++i) fm[i] = wf(load(z.ay[i]), load(z.af[i]), value[i], rate[i]);
  lane_feedback_of_state(b.rhs_lanes, g, y_mid, exact);
  V fm_ub[6];
  control::formulas::split_feedback(fm, y_mid[2], y_mid[3], fm_ub);
  for (int l = 0; l < L; ++l) {
    LaneSet::Lane& ln = b.lane[l];
    if (!ln.entry_ready) continue;
    ln.entry.t = t_new[l];
    for (int i = 0; i < 18; ++i) ln.entry.y[i] = value[i][l], ln.entry.f[i] = rate[i][l];
    Vec6 interpolated, ex;
    for (int i = 0; i < 6; ++i) interpolated[i] = fm_ub[i][l], ex[i] = exact[i][l];
    ln.entry_ok =
        (interpolated - ex).cwiseAbs().maxCoeff() <= ln.dde.abs_tol + ln.dde.rel_tol * ex.cwiseAbs().maxCoeff();
  }
}

// One Dormand-Prince attempt in every lane: runge_kutta_dopri5::do_step_impl with the error
// estimate, then its calc_state at each lane's midpoint, in Boost's order of operations. Compiled
// for AVX-512, AVX2 and the baseline, chosen at load time by the processor (GCC's target_clones):
// the packed doubles of eight lanes fill one AVX-512 register, where the baseline's SSE2 would
// split and spill them. No FMA is used (the library is built with -ffp-contract=off), so every
// clone rounds as the scalar code does.
MSKSTAB_LANE_CLONES void attempt(LaneSet& b) {
  using namespace tableau;
  // The lanes' state, written lane by lane, then read as vectors (idle lanes hold zeros).
  alignas(64) double g[11][L] = {};
  for (int l = 0; l < L; ++l) {
    const LaneSet::Lane& ln = b.lane[l];
    if (!ln.out) continue;
    for (int i = 0; i < 4; ++i) g[i][l] = ln.y[i], g[4 + i][l] = ln.dydt[i];
    g[8][l] = ln.t, g[9][l] = ln.h, g[10][l] = ln.t_new;
  }
  VState x, f, k2, k3, k4, k5, k6, tmp, out, f_out, xerr, dense;
  V t, dt, t_new;
  std::memcpy(x.data(), g[0], sizeof x);
  std::memcpy(f.data(), g[4], sizeof f);
  std::memcpy(&t, g[8], sizeof t);
  std::memcpy(&dt, g[9], sizeof dt);
  std::memcpy(&t_new, g[10], sizeof t_new);
  for (int i = 0; i < 4; ++i) tmp[i] = 1.0 * x[i] + dt * b21 * f[i];
  evaluate_lanes(b, tmp, t + dt * a2, k2, false);
  for (int i = 0; i < 4; ++i) tmp[i] = 1.0 * x[i] + dt * b31 * f[i] + dt * b32 * k2[i];
  evaluate_lanes(b, tmp, t + dt * a3, k3, false);
  for (int i = 0; i < 4; ++i) tmp[i] = 1.0 * x[i] + dt * b41 * f[i] + dt * b42 * k2[i] + dt * b43 * k3[i];
  evaluate_lanes(b, tmp, t + dt * a4, k4, false);
  for (int i = 0; i < 4; ++i)
    tmp[i] = 1.0 * x[i] + dt * b51 * f[i] + dt * b52 * k2[i] + dt * b53 * k3[i] + dt * b54 * k4[i];
  evaluate_lanes(b, tmp, t + dt * a5, k5, false);
  for (int i = 0; i < 4; ++i)
    tmp[i] = 1.0 * x[i] + dt * b61 * f[i] + dt * b62 * k2[i] + dt * b63 * k3[i] + dt * b64 * k4[i] + dt * b65 * k5[i];
  evaluate_lanes(b, tmp, t + dt, k6, false);
  for (int i = 0; i < 4; ++i)
    out[i] = 1.0 * x[i] + dt * c1 * f[i] + dt * c3 * k3[i] + dt * c4 * k4[i] + dt * c5 * k5[i] + dt * c6 * k6[i];
  V sincos_out[4];  // of theta at `out`, for its feedback-history entry
  evaluate_lanes(b, out, t + dt, f_out, true, &sincos_out);
  for (int i = 0; i < 4; ++i)
    xerr[i] = dt * dc1 * f[i] + dt * dc3 * k3[i] + dt * dc4 * k4[i] + dt * dc5 * k5[i] + dt * dc6 * k6[i] +
              dt * dc7 * f_out[i];
  // calc_state(t_mid, ..., x, f, t, out, f_out, t_new)
  const V span = t_new - t;
  const V theta = (0.5 * (t + t_new) - t) / span;
  const V X1 = 5.0 * (2558722523.0 - 31403016.0 * theta) / 11282082432.0;
  const V X3 = 100.0 * (882725551.0 - 15701508.0 * theta) / 32700410799.0;
  const V X4 = 25.0 * (443332067.0 - 31403016.0 * theta) / 1880347072.0;
  const V X5 = 32805.0 * (23143187.0 - 3489224.0 * theta) / 199316789632.0;
  const V X6 = 55.0 * (29972135.0 - 7076736.0 * theta) / 822651844.0;
  const V X7 = 10.0 * (7414447.0 - 829305.0 * theta) / 29380423.0;
  const V theta_m_1 = theta - 1.0, theta_sq = theta * theta;
  const V A = theta_sq * (3.0 - 2.0 * theta), B = theta_sq * theta_m_1, C = theta_sq * theta_m_1 * theta_m_1;
  const V D = theta * theta_m_1 * theta_m_1;
  const V b1t = A * c1 - C * X1 + D, b3t = A * c3 + C * X3, b4t = A * c4 - C * X4, b5t = A * c5 + C * X5,
          b6t = A * c6 - C * X6, b7t = B + C * X7;
  for (int i = 0; i < 4; ++i)
    dense[i] = 1.0 * x[i] + span * b1t * f[i] + span * b3t * k3[i] + span * b4t * k4[i] + span * b5t * k5[i] +
               span * b6t * k6[i] + span * b7t * f_out[i];
  evaluate_entries(b, x, f, t, t_new, out, f_out, sincos_out);
  // The divisions of the error checks (decide()): Boost's default_error_checker, |x_err| /
  // (eps_abs + eps_rel (|x| + |dt| |x'|)), and detail::DdeIntegrator::interpolation_error, the cubic
  // Hermite interpolant against the dense output at mid-step.
  alignas(64) double err_part[4][L], check_part[4][L];
  const V abs_tol = load(b.tol.abs), rel_tol = load(b.tol.rel);
  const LaneHermite mid(t, t_new, 0.5 * (t + t_new));
  for (int i = 0; i < 4; ++i) {
    const V e = vabs(xerr[i]) / (abs_tol + rel_tol * (1.0 * vabs(x[i]) + 1.0 * vabs(dt) * vabs(f[i])));
    const V c = vabs(mid(x[i], f[i], out[i], f_out[i]) - dense[i]) /
                (abs_tol + rel_tol * (vabs(dense[i]) + 0.5 * (t_new - t) * vabs(f[i])));
    std::memcpy(err_part[i], &e, sizeof e);
    std::memcpy(check_part[i], &c, sizeof c);
  }
  for (int l = 0; l < L; ++l)
    if (b.lane[l].out && !b.decide(b.lane[l], l, out, f_out, err_part, check_part)) b.finish(b.lane[l]);
}

}  // namespace

BatchSimulator::BatchSimulator() = default;
BatchSimulator::~BatchSimulator() = default;
BatchSimulator::BatchSimulator(BatchSimulator&&) noexcept = default;
BatchSimulator& BatchSimulator::operator=(BatchSimulator&&) noexcept = default;

void BatchSimulator::run(std::span<const Scenario> scenarios, std::span<Outcome> outcomes, const StopToken& stop) {
  MSKSTAB_DEMAND(scenarios.size() == outcomes.size());
  // The lanes' state is allocated by the thread that runs them, on its first call: allocated back
  // to back by the thread that made the simulators (one per worker of a sweep), the workers' states
  // share cache lines and the same runs take longer (docs/performance.md, "Design choices").
  if (!lanes_) lanes_ = std::make_unique<LaneSet>();
  LaneSet& b = *lanes_;

  for (LaneSet::Lane& ln : b.lane) ln.out = nullptr;  // a cancelled call may have left runs behind
  // The runs the lanes take: dopri5, packed muscles, the same arm as the first of them, constant
  // gains (a gain schedule runs one by one: its feedback is recomputed from the delayed state).
  b.rhs.reset();
  std::vector<std::size_t> queue;
  for (std::size_t i = 0; i < scenarios.size(); ++i) {
    const Scenario& s = scenarios[i];
    if (kLanesAvailable && s.options.method == Method::Dopri5 && !s.controller.schedule) {
      const ArmRhsConstants c(s.model);
      if (c.usable && !b.rhs) {
        b.rhs.emplace(c);
        b.rhs_lanes = broadcast<V>(*b.rhs);
      }
      if (c.usable && same_arm(c, *b.rhs)) {
        queue.push_back(i);
        continue;
      }
    }
    outcomes[i] = one_by_one_.run(s, stop);
  }
  lane_runs_ = queue.size();
  std::size_t next = 0;
  // Gives the lane its next run (a run that ends at its first point is finished at once).
  const auto fill = [&](LaneSet::Lane& ln) {
    while (next < queue.size()) {
      const std::size_t i = queue[next++];
      if (b.start(ln, scenarios[i], outcomes[i])) return;
      b.finish(ln);
    }
  };
  for (LaneSet::Lane& ln : b.lane) fill(ln);
  for (;;) {
    bool any = false;
    for (LaneSet::Lane& ln : b.lane)
      while (ln.out && !b.prepare(ln)) {
        b.finish(ln);
        fill(ln);
      }
    for (LaneSet::Lane& ln : b.lane) any = any || ln.out;
    if (!any) break;
    stop.throw_if_stopped();  // a long run stays interruptible: one relaxed load an attempt of the lanes
    attempt(b);
    for (LaneSet::Lane& ln : b.lane)
      if (!ln.out) fill(ln);
  }
}

}  // namespace mskstab::simulation
