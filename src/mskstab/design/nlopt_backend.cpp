#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

#include <fmt/format.h>
#include <nlopt.hpp>

#include "mskstab/design/internal/cancellation.hpp"
#include "mskstab/design/problem.hpp"
#include "mskstab/error.hpp"
#include "mskstab/stop.hpp"

namespace mskstab::design {

namespace {

struct Context {
  const Problem* p;
  SolverSummary* s;
  bool penalised;
  double penalty;
  Vector g;
};

double violation(const Problem& p, const Vector& x, Vector& g) {
  if (p.m() == 0) return 0;
  g.assign(p.m(), 0.0);
  p.constraints(x, g);
  double v = 0;
  for (double gi : g) v = std::max(v, std::isfinite(gi) ? gi : std::numeric_limits<double>::max());
  return v;
}

double objective(unsigned n, const double* x, double* grad, void* data) {
  auto* c = static_cast<Context*>(data);
  const Vector v(x, x + n);
  if (grad) {  // gradient-based algorithms (LD_*): exact where supplied, else central differences
    Vector g;
    if (c->p->objective_gradient)
      c->p->objective_gradient(v, g);
    else
      finite_difference_gradient(c->p->objective, v, c->p->lower, c->p->upper, 1e-6, g);
    std::copy(g.begin(), g.end(), grad);
  }
  double f = c->p->objective(v);
  if (!std::isfinite(f)) f = 1e30;  // a diverged simulation is a very bad, finite objective
  const double viol = violation(*c->p, v, c->g);
  c->s->history.push_back({v, f, viol});
  if (c->penalised)
    for (double gi : c->g) f += c->penalty * std::pow(std::max(0.0, std::isfinite(gi) ? gi : 1e10), 2);
  return f;
}

struct ConstraintData {
  Context* c;
  std::size_t i;
};

double constraint(unsigned n, const double* x, double* grad, void* data) {
  auto* d = static_cast<ConstraintData*>(data);
  const Problem& p = *d->c->p;
  Vector g;
  const Vector v(x, x + n);
  violation(p, v, g);
  if (grad) {
    Vector row;
    if (p.constraint_jacobian) {
      std::vector<Vector> J;
      p.constraint_jacobian(v, J);
      row = J[d->i];
    } else {
      finite_difference_gradient(
          [&](const Vector& y) {
            Vector gy;
            violation(p, y, gy);
            return gy[d->i];
          },
          v, p.lower, p.upper, 1e-6, row);
    }
    std::copy(row.begin(), row.end(), grad);
  }
  return std::isfinite(g[d->i]) ? g[d->i] : 1e30;
}

nlopt::algorithm parse(const std::string& name, const char* field) {
  const nlopt_algorithm a = nlopt_algorithm_from_string(name.c_str());
  require_field(static_cast<int>(a) >= 0, field,
                " = \"{}\"; it must be an NLopt algorithm name such as GN_ISRES, GN_DIRECT_L, GN_CRS2_LM, LN_COBYLA, "
                "LN_BOBYQA or LD_SLSQP.",
                printable(name));
  return static_cast<nlopt::algorithm>(a);
}

// Runs one NLopt stage from x; returns the termination code's name.
std::string run_stage(const Problem& p, nlopt::algorithm alg, int max_eval, const NloptOptions& o, Vector& x,
                      SolverSummary& s) {
  nlopt::opt opt(alg, static_cast<unsigned>(p.n()));
  opt.set_lower_bounds(p.lower);
  opt.set_upper_bounds(p.upper);
  opt.set_maxeval(max_eval);
  opt.set_xtol_rel(o.xtol_rel);
  if (o.population > 0) opt.set_population(static_cast<unsigned>(o.population));
  Context ctx{&p, &s, false, o.penalty, {}};
  std::vector<ConstraintData> cd;
  cd.reserve(p.m());
  for (std::size_t i = 0; i < p.m(); ++i) cd.push_back({&ctx, i});
  try {
    for (auto& d : cd) opt.add_inequality_constraint(constraint, &d, o.constraint_tol);
  } catch (const std::invalid_argument&) {
    opt.remove_inequality_constraints();
    ctx.penalised = true;  // this algorithm has no constraints: quadratic penalty
  }
  opt.set_min_objective(objective, &ctx);
  double f = 0;
  for (std::size_t i = 0; i < x.size(); ++i) x[i] = std::clamp(x[i], p.lower[i], p.upper[i]);
  std::string term;
  try {
    term = nlopt_result_to_string(static_cast<nlopt_result>(opt.optimize(x, f)));
  } catch (const nlopt::roundoff_limited&) { term = "NLOPT_ROUNDOFF_LIMITED"; } catch (const nlopt::forced_stop&) {
    term = "NLOPT_FORCED_STOP";
  } catch (const std::exception& e) { term = std::string("NLOPT_FAILURE: ") + e.what(); }
  return term;
}

}  // namespace

void NloptOptions::validate() const {
  if (!algorithm.empty()) parse(algorithm, "algorithm");
  if (!local_algorithm.empty()) parse(local_algorithm, "local_algorithm");
}

SolverSummary solve_nlopt(const Problem& problem, const NloptOptions& o) {
  o.validate();
  // NLopt turns a Cancelled thrown by the objective into a failure: it is raised again after the stage.
  bool cancelled = false;
  const Problem p = internal::noting_cancellation(problem, cancelled);
  SolverSummary s;
  nlopt::srand(o.seed);
  Vector x = p.start;
  for (std::size_t i = 0; i < x.size(); ++i) x[i] = std::clamp(x[i], p.lower[i], p.upper[i]);
  {  // the start is always a candidate: a result is never worse than where it began
    Vector g;
    const double f = p.objective(x);
    s.history.push_back({x, std::isfinite(f) ? f : 1e30, violation(p, x, g)});
  }
  std::string term, last;  // every stage's code, and the last stage's
  if (!o.algorithm.empty()) last = term = run_stage(p, parse(o.algorithm, "algorithm"), o.max_evaluations, o, x, s);
  if (cancelled) throw Cancelled();
  // Polish from the best feasible point seen (stochastic global stages may end elsewhere).
  auto best = [&]() {
    const Evaluation* b = nullptr;
    for (const auto& e : s.history) {
      const bool feas = e.max_violation <= o.constraint_tol, bfeas = b && b->max_violation <= o.constraint_tol;
      if (!b || (feas && !bfeas) ||
          (feas == bfeas && (feas ? e.objective < b->objective : e.max_violation < b->max_violation)))
        b = &e;
    }
    return b;
  };
  if (const Evaluation* b = best()) x = b->x;
  if (!o.local_algorithm.empty() && o.local_evaluations > 0) {  // NLopt would read a budget of 0 as none
    last = run_stage(p, parse(o.local_algorithm, "local_algorithm"), o.local_evaluations, o, x, s);
    if (cancelled) throw Cancelled();
    term = term.empty() ? last : term + " + " + last;
  }
  const Evaluation* b = best();
  MSKSTAB_DEMAND(b != nullptr);
  s.x = b->x;
  s.objective = b->objective;
  s.max_violation = b->max_violation;
  s.feasible = b->max_violation <= o.constraint_tol;
  s.evaluations = s.history.size();
  s.termination = term;
  const bool failed = term.find("FAILURE") != std::string::npos;
  // What the last stage reached (a global stage that used its budget, polished by a local stage
  // that converged, ends "MAXEVAL_REACHED + XTOL_REACHED": converged locally, not proven optimal).
  const bool converged =
      last == "SUCCESS" || last == "XTOL_REACHED" || last == "FTOL_REACHED" || last == "STOPVAL_REACHED";
  const bool budget = last == "MAXEVAL_REACHED" || last == "MAXTIME_REACHED";
  s.status = !s.feasible ? SolverStatus::Infeasible
             : failed    ? SolverStatus::Failed
             : converged ? SolverStatus::ConvergedLocally
             : budget    ? SolverStatus::BudgetExhausted
                         : SolverStatus::Stopped;
  s.converged = s.status == SolverStatus::ConvergedLocally;
  s.message =
      s.feasible
          ? fmt::format("best feasible objective {:.6g} after {} evaluations ({})", s.objective, s.evaluations, term)
          : fmt::format("no feasible point found in {} evaluations: least constraint violation {:.4g} ({})",
                        s.evaluations, s.max_violation, term);
  return s;
}

Problem internal::noting_cancellation(const Problem& p, bool& cancelled) {
  const auto noting = [&cancelled]<class F>(const F& f) -> F {
    if (!f) return f;
    return [f, &cancelled](auto&&... args) {
      try {
        return f(std::forward<decltype(args)>(args)...);
      } catch (const Cancelled&) {
        cancelled = true;
        throw;
      }
    };
  };
  Problem q = p;
  q.objective = noting(p.objective);
  q.constraints = noting(p.constraints);
  q.objective_gradient = noting(p.objective_gradient);
  q.constraint_jacobian = noting(p.constraint_jacobian);
  q.lagrangian_hessian = noting(p.lagrangian_hessian);
  return q;
}

void finite_difference_gradient(const std::function<double(const Vector&)>& f, const Vector& x, const Vector& lower,
                                const Vector& upper, double rel, Vector& grad) {
  grad.assign(x.size(), 0.0);
  Vector y = x;
  for (std::size_t i = 0; i < x.size(); ++i) {
    const double h = rel * std::max(1.0, std::abs(x[i]));
    const double a = std::max(lower[i], x[i] - h), b = std::min(upper[i], x[i] + h);
    y[i] = b;
    const double fb = f(y);
    y[i] = a;
    const double fa = f(y);
    y[i] = x[i];
    grad[i] = b > a ? (fb - fa) / (b - a) : 0.0;
  }
}

}  // namespace mskstab::design
