#pragma once
// Exact local stability of the linearised delay system (docs/model.md, "Local exact stability"):
//   det Delta(s) = 0,  Delta(s) = s^2 M + s D + K + e^{-sT} (s Bv + Bp),
// with a certificate of completeness (after DDE-BIFTOOL's dde_stst_eig_cheb, which doubles the
// Chebyshev nodes until the roots meet a residual target, and QPmR's argument-principle check).
//
// Candidates: eigenvalues of a Chebyshev collocation of the infinitesimal generator of the delay
// system (Breda, Maset, Vermiglio) on N + 1 nodes, each polished by Newton's method on det Delta in
// Schroeder's form s <- s - f f' / (f'^2 - f f''), which converges fast for double roots too.
// Certificate: the region {Re s >= sigma, |s| <= R(sigma)}, sigma a little left of both 0 and the
// rightmost root found, holds every root with Re s >= sigma (root_count.hpp); the argument principle
// counts them; the multiplicity of each root found is counted on a small square around it. When the
// roots found in the region fall short of the count, N doubles, up to max_collocation_points, then
// grows by half up to adaptive_collocation_points while each step finds more of them; if the two
// never agree the result is incomplete and its verdict "undecided" (or "unstable" when a root with
// Re s > 0 was found, which proves instability on its own; unstable_count_at_least says how many).
//
// The listed roots: those right of a complete region are the true rightmost ones; with
// certify_listed a region left of the last one listed is counted too (N raised as above until every
// root in it is found), else the roots left of the region are labelled as found only.
//
// Each count stops after max_contour_evaluations evaluations (then "undecided"). Delay margins:
// delay_margins.hpp.
#include <complex>
#include <limits>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "mskstab/enum_names.hpp"
#include "mskstab/fields.hpp"
#include "mskstab/stability/characteristic.hpp"
#include "mskstab/stability/linearization.hpp"
#include "mskstab/stability/root_count.hpp"
#include "mskstab/stop.hpp"

namespace mskstab::stability {

struct RootOptions {
  int collocation_points = 12;  // N of the first attempt: Chebyshev nodes on [-T, 0] (generator of size 4(N+1)), >= 4
  int max_collocation_points = 192;  // N doubles up to this before the result is "undecided", >= collocation_points
  // Beyond max_collocation_points N grows by half, up to this, while each step finds more roots in
  // the region (at or below max_collocation_points: never).
  int adaptive_collocation_points = 400;
  // Also certify that the listed roots are the rightmost ones: count a region left of the last one
  // listed, raising N as above until its roots are all found (Roots::listed_complete_down_to). Set
  // by roots_analysis; off for the charts and the tuner, which use the abscissa only.
  bool certify_listed = false;
  int count = 8;                                    // rightmost roots to report (with multiplicity), >= 1
  int newton_iterations = 40;                       // per root
  std::size_t max_contour_evaluations = 1'000'000;  // det Delta evaluations per argument-principle count
  int max_crossings = 10'000;  // delay margins: crossing delays examined; beyond, the scan is "undecided"
  // The run's request to stop (not configured): polled between collocation attempts, contour
  // evaluations and delay intervals (Cancelled).
  StopToken stop;
  void validate() const;
  // The keys of [analysis.roots] (newton_iterations is not configurable).
  template <class A>
  void describe(A& a) {
    a.integer("collocation_points", collocation_points,
              {"", closed(4, 400), "Chebyshev nodes N of the first collocation"});
    a.integer("max_collocation_points", max_collocation_points,
              {"", closed(4, 400).with_note("and >= collocation_points"),
               "N doubles up to this until the roots match the argument-principle count; then \"undecided\""});
    a.integer("adaptive_collocation_points", adaptive_collocation_points,
              {"", closed(4, 400),
               "beyond max_collocation_points N grows by half up to this while each step finds more roots in the "
               "certified region (at or below max_collocation_points: off)"});
    a.integer(
        "max_contour_evaluations", max_contour_evaluations,
        {"", closed(100, 1e9), "det Delta evaluations per argument-principle count (x 20 for a whole delay scan)"});
    a.integer("max_crossings", max_crossings,
              {"", closed(1, 1e7), "crossing delays examined by the delay-margin scan; beyond, \"undecided\""});
    a.integer("count", count, {"", closed(1, 1e6), "rightmost characteristic roots reported"});
  }
};
// The same options with the run's request to stop.
inline RootOptions stopping(RootOptions o, StopToken stop) {
  o.stop = std::move(stop);
  return o;
}

enum class Verdict { Stable, Unstable, Undecided };

struct Roots {
  std::vector<Complex> roots;      // rightmost first (conjugates both listed, multiple roots repeated)
  std::vector<double> residuals;   // relative residual |det Delta(s)| / |Delta|_scale^2 of each
  double spectral_abscissa = 0.0;  // max Re s over the roots found [1/s]; exact when complete
  Verdict verdict = Verdict::Undecided;
  bool complete = false;              // every root in `region` was found (count_in_region of them)
  std::optional<int> unstable_count;  // roots with Re s > 0, with multiplicity; known when complete
                                      // and no root is too close to the axis to place
  int unstable_count_at_least = 0;    // roots found with Re s > 0 (with multiplicity, each counted on
                                      // its own square in Re s > 0): proven whether complete or not
  // Every root with Re s >= this was found: the listed roots right of it (the first listed_certified)
  // are the true rightmost ones; the others were found, not certified complete. Empty when incomplete.
  std::optional<double> listed_complete_down_to;
  int listed_certified = 0;
  RootRegion region;                         // sigma and radius of the certified region
  int count_in_region = -1;                  // argument principle; -1 when the count failed
  int found_in_region = 0;                   // roots found there, with multiplicity
  int collocation_points_used = 0;           // N of the last attempt
  std::size_t contour_evaluations = 0;       // det Delta evaluations spent on the counts
  std::size_t list_contour_evaluations = 0;  // ... and on certifying the list (certify_listed)
  bool stable() const { return verdict == Verdict::Stable; }
  // What is proven about the spectral abscissa from above: itself when complete, sigma when the
  // region is empty (every root lies left of it), +inf when the search is incomplete.
  double abscissa_upper_bound() const {
    if (!complete) return std::numeric_limits<double>::infinity();
    return count_in_region > 0 ? spectral_abscissa : region.sigma;
  }
};

// N = 2 (two joints, in closed form) or Eigen::Dynamic (n joints): the same search and certificate.
template <int N>
Roots characteristic_roots(const LinearDelaySystemOf<N>& sys, const RootOptions& options = {});
// The roots of the linearisation of an arm of n joints: the closed-form 2 x 2 functions for two
// joints (to_fixed: the paper's numbers on every two-joint arm), the n x n ones otherwise.
Roots arm_roots(const LinearDelaySystemX& sys, const RootOptions& options = {});

// det Delta(s) and its relative residual scale, exposed for tests.
Complex characteristic_function(const LinearDelaySystem& sys, Complex s);
double relative_residual(const LinearDelaySystem& sys, Complex s);

// The number of roots in Re s >= 0 (with multiplicity), by the argument principle alone; empty
// when a root lies on or too near the imaginary axis.
std::optional<int> unstable_root_count(const LinearDelaySystem& sys, const RootOptions& options = {});

}  // namespace mskstab::stability

MSKSTAB_ENUM_NAMES(mskstab::stability::Verdict, {mskstab::stability::Verdict::Stable, "stable"},
                   {mskstab::stability::Verdict::Unstable, "unstable"},
                   {mskstab::stability::Verdict::Undecided, "undecided"});
