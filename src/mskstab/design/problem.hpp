#pragma once
// A bound-constrained nonlinear program with inequality constraints, and the solver summary
// (after Ceres: options, problem, summary; a solver's failure is data, not an exception).
//   minimise f(x)  subject to  lower <= x <= upper,  g_i(x) <= 0.
// Gradients are exact where the problem supplies them, else central finite differences.
#include <functional>
#include <string>
#include <vector>

#include "mskstab/enum_names.hpp"
#include "mskstab/fields.hpp"

namespace mskstab::design {

using Vector = std::vector<double>;

struct Problem {
  std::vector<std::string> names;  // one per variable
  Vector lower, upper, start;
  Vector scale;  // optional typical size of each variable: Ipopt works on x / scale (empty: x)
  std::function<double(const Vector&)> objective;
  std::vector<std::string> constraint_names;
  std::function<void(const Vector&, Vector&)> constraints;  // g(x), size constraint_names.size()
  // Optional exact derivatives (Ipopt uses them; otherwise finite differences).
  std::function<void(const Vector&, Vector&)> objective_gradient;
  std::function<void(const Vector&, std::vector<Vector>&)> constraint_jacobian;  // rows: d g_i / dx
  // Optional exact Hessian of the Lagrangian sigma f + sum lambda_i g_i (dense, row-major n x n).
  std::function<void(const Vector&, double sigma, const Vector& lambda, Vector& hessian)> lagrangian_hessian;

  std::size_t n() const { return lower.size(); }
  std::size_t m() const { return constraint_names.size(); }
};

struct Evaluation {
  Vector x;
  double objective;
  double max_violation;  // max_i max(0, g_i)
};

// How a solve ended, saying what was reached and nothing more (no solver here proves a global
// optimum): the best point meets every constraint and the last stage met its convergence test, a
// local one ("converged_locally": NLopt's xtol/ftol, Ipopt's KKT tolerance); it meets them and the
// last stage ran out of its evaluation or iteration budget ("budget_exhausted"); it meets them and
// the solver stopped for another reason ("stopped": round-off, a step too small); it violates some
// ("infeasible"); or the solver failed.
enum class SolverStatus { ConvergedLocally, BudgetExhausted, Stopped, Infeasible, Failed };

struct SolverSummary {
  Vector x;
  double objective = 0;
  double max_violation = 0;
  bool feasible = false;  // max violation within the tolerance
  SolverStatus status = SolverStatus::Failed;
  bool converged = false;   // status == ConvergedLocally
  std::string termination;  // the solver's own termination code, e.g. "NLOPT_XTOL_REACHED", "Solve_Succeeded"
  std::string message;      // one line for a person
  std::size_t evaluations = 0;
  std::vector<Evaluation> history;  // every objective evaluation, in order
  Vector multipliers;               // constraint multipliers where the solver reports them (Ipopt)
};

struct NloptOptions {
  std::string algorithm = "GN_DIRECT_L";      // global stage, by NLopt name; "" for none (deterministic default)
  std::string local_algorithm = "LN_COBYLA";  // local polish; "" for none
  int max_evaluations = 1500;                 // global stage
  int local_evaluations = 300;
  double xtol_rel = 1e-6;
  double constraint_tol = 1e-6;
  double penalty = 1e3;  // for algorithms without constraints: f + penalty * sum max(0, g)^2
  unsigned seed = 1;
  int population = 0;     // stochastic global algorithms; 0 = NLopt's default
  void validate() const;  // algorithm names known to NLopt
  // The keys of [design.nlopt] (the tolerances, penalty and population are not configurable).
  template <class A>
  void describe(A& a) {
    a.text("algorithm", algorithm,
           {"", {}, "global stage by NLopt name (GN_DIRECT_L, GN_CRS2_LM, GN_ISRES, ...); \"\" for none"});
    a.text("local_algorithm", local_algorithm,
           {"", {}, "local polish (LN_COBYLA, LN_BOBYQA, LD_SLSQP, ...); \"\" for none"});
    a.integer("max_evaluations", max_evaluations, {"", closed(1, 1e7), "global stage budget"});
    a.integer("local_evaluations", local_evaluations, {"", closed(0, 1e7), "local stage budget; 0 = no local stage"});
    a.integer("seed", seed, {"", closed(0, 4294967295.0), "random seed (stochastic algorithms)"});
  }
};

struct IpoptOptions {
  int max_iterations = 200;
  double tol = 1e-8;
  double constraint_tol = 1e-6;
  double fd_step = 1e-6;  // relative central-difference step where derivatives are not supplied
  int print_level = 0;
  bool exact_hessian = false;  // use Problem::lagrangian_hessian (else limited-memory quasi-Newton)
  // The keys of [design.ipopt].
  template <class A>
  void describe(A& a) {
    a.integer("max_iterations", max_iterations, {"", closed(1, 1e6), "iteration limit"});
  }
};

SolverSummary solve_nlopt(const Problem& problem, const NloptOptions& options);
SolverSummary solve_ipopt(const Problem& problem, const IpoptOptions& options);

// Central-difference gradient of f at x, within the bounds.
void finite_difference_gradient(const std::function<double(const Vector&)>& f, const Vector& x, const Vector& lower,
                                const Vector& upper, double rel_step, Vector& grad);

}  // namespace mskstab::design

MSKSTAB_ENUM_NAMES(mskstab::design::SolverStatus,
                   {mskstab::design::SolverStatus::ConvergedLocally, "converged_locally"},
                   {mskstab::design::SolverStatus::BudgetExhausted, "budget_exhausted"},
                   {mskstab::design::SolverStatus::Stopped, "stopped"},
                   {mskstab::design::SolverStatus::Infeasible, "infeasible"},
                   {mskstab::design::SolverStatus::Failed, "failed"});
