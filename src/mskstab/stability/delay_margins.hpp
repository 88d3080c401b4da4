#pragma once
// Delay margins and stable delay intervals of the linearised system, certified.
//
// Crossings. A root crosses the imaginary axis at s = i w for some delay iff
// det(P(w) + z Q(w)) = a0(w) + a1(w) z + a2(w) z^2 has a root z = e^{-i w T} on the unit circle
// (P = -w^2 M + i w D + K, Q = i w Bv + Bp); then p and its reciprocal p*(z) = z^2 conj p(1/conj z)
// share that root, so their resultant
//   S(w) = (|a2|^2 - |a0|^2)^2 - |a2 conj(a1) - a1 conj(a0)|^2,
// a real polynomial of degree <= 16, vanishes (the Kronecker condition of Chen, Gu and Nett 1995 in
// scalar form). No crossing has w > R(0) (root_count.hpp; at sigma = 0 the bound does not depend
// on T). The real zeros of S on [0, R(0)] are isolated by bisection with a validated test: an
// interval [m - h, m + h] is dropped only when |S(m)| exceeds sum_j>=1 |S^(j)(m)| h^j / j! (the
// polynomial's own, finite Taylor expansion) plus the rounding bounds of the computed coefficients
// and of their evaluation, bounded by the polynomial with absolute coefficients; a simple zero is
// isolated when S' provably keeps its sign (the same test on S') and S changes sign; an interval that cannot be resolved at a relative width of 1e-10 is kept as a candidate,
// and a window of relative width 1e-8 around each of its crossing delays stays undecided (an extra
// cut is harmless, a missed one would not be). At each candidate every z with |z| = 1 (to a tolerance) gives the
// crossing delays T0 + 2 pi m / w, T0 from the phase of z, each pair (w, T0) polished by Newton's
// method on det Delta(i w; T) = 0.
//
// Intervals. [0, t_max] is cut at every crossing delay; the stability of each open interval is the
// argument-principle count of roots in Re s >= 0 at its midpoint (root_count.hpp), so a cut that is
// not a stability switch costs one count and changes nothing.
//
// Precision: the resultant is built and isolated in double; where that cannot finish (its
// coefficients cancel, e.g. FB at a nearly singular target, det Bp ~ det(J)^2), again in quadruple
// precision, with the same validated tests.
//
// Margin: a number only when proven (0 when unstable without delay); when the first interval that
// is not stable is undecided, or the count at T = 0 fails, it is empty with margin_reason, and
// stable_below says what is proven.
//
// Budgets: at most max_crossings crossing delays are examined and 20 max_contour_evaluations
// evaluations spent on the counts; an isolation that cannot finish leaves the whole scan undecided.
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "mskstab/stability/roots.hpp"

namespace mskstab::stability {

// What cut a delay scan short: nothing, the crossing budget (RootOptions::max_crossings), the evaluation
// budget of the counts (RootOptions::max_contour_evaluations), or crossing frequencies that could not be
// isolated (an ill-conditioned system).
enum class ScanLimit { None, MaxCrossings, MaxContourEvaluations, IllConditioned };

// An imaginary-axis crossing: roots +-i omega at delay T.
struct Crossing {
  double delay;  // [s]
  double omega;  // [rad/s]
};

// Stability on an open interval of delays between consecutive crossings.
struct DelayInterval {
  double from, to;          // [s]
  Verdict verdict;          // from the argument-principle count at the midpoint
  int unstable_count = -1;  // roots with Re s > 0 at the midpoint; -1 when undecided
};

struct DelayMargins {
  bool stable_at_zero = false;  // every root of the undelayed system in Re s < 0 (certified)
  Verdict at_zero = Verdict::Undecided;
  double omega_bound = 0;                    // R(0): no crossing has |omega| above it [rad/s]
  std::vector<double> crossing_frequencies;  // every omega > 0 at which a root crosses for some T (polished)
  bool frequencies_complete = true;          // false: the isolation of the crossing frequencies ran out
  std::vector<Crossing> crossings;           // every crossing with delay in (0, t_max], sorted by delay
  std::vector<DelayInterval> intervals;      // [0, t_max] cut at the crossings, each with its verdict
  // The stable intervals of `intervals` (open; from = 0 belongs to it when stable at zero).
  std::vector<std::pair<double, double>> stable_intervals;
  // The first T at which stability is lost (0: unstable without delay), only when that is proven;
  // empty when stable up to t_max, or when an undecided interval (or the count at T = 0) leaves it
  // open: then margin_reason says which.
  std::optional<double> delay_margin;
  bool margin_certified = true;         // false when an undecided interval or count leaves the margin open
  std::string margin_reason;            // why delay_margin is empty; empty when it holds the margin
  std::optional<double> stable_below;   // not certified but stable at 0: proven stable on [0, this)
  std::optional<double> unstable_from;  // ... and proven unstable just after this: the margin lies between
  bool delay_independent = false;       // no crossing for any delay at all
  // Every interval below this delay got its verdict from a count; t_max unless a budget ran out.
  double certified_up_to = 0;
  ScanLimit limited_by = ScanLimit::None;
};

// N = 2 (two joints: the resultant above) or Eigen::Dynamic (n joints: the Schur-Cohn determinant of
// det(P + z Q), delay_margins.cpp, whose zeros are isolated by the same validated tests).
template <int N>
DelayMargins delay_margins(const LinearDelaySystemOf<N>& sys, double t_max, const RootOptions& options = {});

// A candidate crossing frequency: an isolated simple zero of S, or an interval of relative width
// 1e-10 that could not be resolved further (a multiple zero, or one hidden by rounding).
struct CandidateFrequency {
  double omega;  // [rad/s]
  bool isolated;
};
// The candidate crossing frequencies in (0, omega_max], by the validated isolation of the real zeros
// of S (above); empty optional when the isolation ran out of its budget.
template <int N>
std::optional<std::vector<CandidateFrequency>> crossing_frequencies(const LinearDelaySystemOf<N>& sys,
                                                                    double omega_max);

}  // namespace mskstab::stability

MSKSTAB_ENUM_NAMES(mskstab::stability::ScanLimit, {mskstab::stability::ScanLimit::None, "none"},
                   {mskstab::stability::ScanLimit::MaxCrossings, "max_crossings"},
                   {mskstab::stability::ScanLimit::MaxContourEvaluations, "max_contour_evaluations"},
                   {mskstab::stability::ScanLimit::IllConditioned,
                    "crossing frequencies not isolated (ill-conditioned)"});
