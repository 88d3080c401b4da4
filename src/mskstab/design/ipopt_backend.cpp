#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <mutex>

#include <fmt/format.h>
#include <IpIpoptApplication.hpp>
#include <IpTNLP.hpp>

#include "mskstab/design/internal/cancellation.hpp"
#include "mskstab/design/problem.hpp"
#include "mskstab/stop.hpp"

namespace mskstab::design {

namespace {

using Ipopt::Index;
using Ipopt::Number;

// The Problem as an Ipopt TNLP: g(x) <= 0 as constraints with bounds (-inf, 0].
class Nlp : public Ipopt::TNLP {
 public:
  Nlp(const Problem& p, const IpoptOptions& o, SolverSummary& s) : p_(p), o_(o), s_(s) {}

  bool get_nlp_info(Index& n, Index& m, Index& nnz_jac, Index& nnz_h, IndexStyleEnum& style) override {
    n = static_cast<Index>(p_.n());
    m = static_cast<Index>(p_.m());
    nnz_jac = n * m;
    nnz_h = n * (n + 1) / 2;
    style = C_STYLE;
    return true;
  }
  bool get_bounds_info(Index n, Number* xl, Number* xu, Index m, Number* gl, Number* gu) override {
    for (Index i = 0; i < n; ++i) {
      xl[i] = p_.lower[i];
      xu[i] = p_.upper[i];
    }
    for (Index j = 0; j < m; ++j) {
      gl[j] = -1e20;
      gu[j] = 0.0;
    }
    return true;
  }
  bool get_starting_point(Index n, bool, Number* x, bool, Number*, Number*, Index, bool, Number*) override {
    for (Index i = 0; i < n; ++i) x[i] = p_.start[i];
    return true;
  }
  bool eval_f(Index n, const Number* x, bool, Number& f) override {
    const Vector v(x, x + n);
    f = p_.objective(v);
    if (!std::isfinite(f)) return false;  // Ipopt backtracks
    Vector g;
    double viol = 0;
    if (p_.m()) {
      g.resize(p_.m());
      p_.constraints(v, g);
      for (double gi : g) viol = std::max(viol, gi);
    }
    s_.history.push_back({v, f, viol});
    return true;
  }
  bool eval_grad_f(Index n, const Number* x, bool, Number* grad) override {
    const Vector v(x, x + n);
    Vector g;
    if (p_.objective_gradient)
      p_.objective_gradient(v, g);
    else
      finite_difference_gradient(p_.objective, v, p_.lower, p_.upper, o_.fd_step, g);
    for (Index i = 0; i < n; ++i) grad[i] = g[i];
    return std::all_of(g.begin(), g.end(), [](double d) { return std::isfinite(d); });
  }
  bool eval_g(Index n, const Number* x, bool, Index m, Number* g) override {
    if (m == 0) return true;
    Vector out(m);
    p_.constraints(Vector(x, x + n), out);
    for (Index j = 0; j < m; ++j) g[j] = out[j];
    return std::all_of(out.begin(), out.end(), [](double d) { return std::isfinite(d); });
  }
  bool eval_jac_g(Index n, const Number* x, bool, Index m, Index, Index* iRow, Index* jCol, Number* values) override {
    if (!values) {
      for (Index j = 0, k = 0; j < m; ++j)
        for (Index i = 0; i < n; ++i, ++k) {
          iRow[k] = j;
          jCol[k] = i;
        }
      return true;
    }
    const Vector v(x, x + n);
    std::vector<Vector> J;
    if (p_.constraint_jacobian) {
      p_.constraint_jacobian(v, J);
    } else {
      J.assign(m, Vector(n));
      for (Index j = 0; j < m; ++j) {
        Vector row;
        finite_difference_gradient(
            [&](const Vector& y) {
              Vector g(m);
              p_.constraints(y, g);
              return g[j];
            },
            v, p_.lower, p_.upper, o_.fd_step, row);
        J[j] = row;
      }
    }
    for (Index j = 0, k = 0; j < m; ++j)
      for (Index i = 0; i < n; ++i, ++k) values[k] = J[j][i];
    return true;
  }
  bool eval_h(Index n, const Number* x, bool, Number sigma, Index m, const Number* lambda, bool, Index, Index* iRow,
              Index* jCol, Number* values) override {
    if (!p_.lagrangian_hessian) return false;
    if (!values) {
      for (Index r = 0, k = 0; r < n; ++r)
        for (Index c = 0; c <= r; ++c, ++k) {
          iRow[k] = r;
          jCol[k] = c;
        }
      return true;
    }
    Vector H;
    p_.lagrangian_hessian(Vector(x, x + n), sigma, Vector(lambda, lambda + m), H);
    for (Index r = 0, k = 0; r < n; ++r)
      for (Index c = 0; c <= r; ++c, ++k) values[k] = H[r * n + c];
    return true;
  }
  bool get_scaling_parameters(Number& obj_scaling, bool& use_x_scaling, Index n, Number* x_scaling, bool& use_g_scaling,
                              Index, Number*) override {
    obj_scaling = 1.0;
    use_g_scaling = false;
    use_x_scaling = !p_.scale.empty();
    for (Index i = 0; use_x_scaling && i < n; ++i) x_scaling[i] = 1.0 / p_.scale[i];
    return true;
  }
  void finalize_solution(Ipopt::SolverReturn status, Index n, const Number* x, const Number*, const Number*, Index m,
                         const Number* g, const Number* lambda, Number f, const Ipopt::IpoptData*,
                         Ipopt::IpoptCalculatedQuantities*) override {
    s_.x.assign(x, x + n);
    s_.objective = f;
    s_.max_violation = 0;
    for (Index j = 0; j < m; ++j) s_.max_violation = std::max(s_.max_violation, g[j]);
    s_.multipliers.assign(lambda, lambda + m);
    status_ = status;
  }
  Ipopt::SolverReturn status_ = Ipopt::INTERNAL_ERROR;

 private:
  const Problem& p_;
  const IpoptOptions& o_;
  SolverSummary& s_;
};

}  // namespace

SolverSummary solve_ipopt(const Problem& problem, const IpoptOptions& o) {
  // Ipopt's linear solver (sequential MUMPS) keeps process-wide state: one solve at a time, whatever
  // the threads that call (Python threads, say).
  static std::mutex one_at_a_time;
  const std::lock_guard<std::mutex> lock(one_at_a_time);
  SolverSummary s;
  bool cancelled = false;
  const Problem p = internal::noting_cancellation(problem, cancelled);
  Ipopt::SmartPtr<Nlp> nlp = new Nlp(p, o, s);
  Ipopt::SmartPtr<Ipopt::IpoptApplication> app = IpoptApplicationFactory();
  app->Options()->SetIntegerValue("print_level", o.print_level);
  app->Options()->SetStringValue("sb", "yes");
  app->Options()->SetIntegerValue("max_iter", o.max_iterations);
  app->Options()->SetNumericValue("tol", o.tol);
  app->Options()->SetNumericValue("constr_viol_tol", o.constraint_tol);
  app->Options()->SetStringValue("hessian_approximation",
                                 o.exact_hessian && p.lagrangian_hessian ? "exact" : "limited-memory");
  if (!p.scale.empty()) app->Options()->SetStringValue("nlp_scaling_method", "user-scaling");
  Ipopt::ApplicationReturnStatus rc = app->Initialize();
  if (rc != Ipopt::Solve_Succeeded) {
    s.status = SolverStatus::Failed;
    s.termination = "Ipopt initialisation failed";
    s.message = s.termination;
    return s;
  }
  rc = app->OptimizeTNLP(Ipopt::SmartPtr<Ipopt::TNLP>(GetRawPtr(nlp)));
  if (cancelled) throw Cancelled();  // Ipopt catches a Cancelled thrown by a callback (NonIpopt_Exception_Thrown)
  static const std::map<int, const char*> names = {
      {Ipopt::Solve_Succeeded, "Solve_Succeeded"},
      {Ipopt::Solved_To_Acceptable_Level, "Solved_To_Acceptable_Level"},
      {Ipopt::Infeasible_Problem_Detected, "Infeasible_Problem_Detected"},
      {Ipopt::Search_Direction_Becomes_Too_Small, "Search_Direction_Becomes_Too_Small"},
      {Ipopt::Diverging_Iterates, "Diverging_Iterates"},
      {Ipopt::User_Requested_Stop, "User_Requested_Stop"},
      {Ipopt::Feasible_Point_Found, "Feasible_Point_Found"},
      {Ipopt::Maximum_Iterations_Exceeded, "Maximum_Iterations_Exceeded"},
      {Ipopt::Restoration_Failed, "Restoration_Failed"},
      {Ipopt::Error_In_Step_Computation, "Error_In_Step_Computation"},
      {Ipopt::Maximum_CpuTime_Exceeded, "Maximum_CpuTime_Exceeded"},
      {Ipopt::Not_Enough_Degrees_Of_Freedom, "Not_Enough_Degrees_Of_Freedom"},
      {Ipopt::Invalid_Problem_Definition, "Invalid_Problem_Definition"},
      {Ipopt::Invalid_Option, "Invalid_Option"},
      {Ipopt::Invalid_Number_Detected, "Invalid_Number_Detected"}};
  const auto it = names.find(static_cast<int>(rc));
  s.termination = it != names.end() ? it->second : fmt::format("Ipopt status {}", static_cast<int>(rc));
  s.evaluations = s.history.size();
  if (s.x.empty()) s.x = p.start;
  s.feasible = s.max_violation <= o.constraint_tol * 10 && rc != Ipopt::Infeasible_Problem_Detected;
  const bool solved = rc == Ipopt::Solve_Succeeded || rc == Ipopt::Solved_To_Acceptable_Level;  // a KKT point
  const bool budget = rc == Ipopt::Maximum_Iterations_Exceeded || rc == Ipopt::Maximum_CpuTime_Exceeded;
  s.status = !s.feasible ? SolverStatus::Infeasible
             : solved    ? SolverStatus::ConvergedLocally
             : budget    ? SolverStatus::BudgetExhausted
                         : SolverStatus::Stopped;
  s.converged = s.status == SolverStatus::ConvergedLocally;
  s.message = s.feasible
                  ? fmt::format("objective {:.6g} after {} evaluations ({})", s.objective, s.evaluations, s.termination)
                  : fmt::format("no feasible point: constraint violation {:.4g} ({})", s.max_violation, s.termination);
  return s;
}

}  // namespace mskstab::design
