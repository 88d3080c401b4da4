#include "mskstab/design/tuning.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>

#include <Eigen/Eigenvalues>
#include <fmt/format.h>

#include "mskstab/error.hpp"
#include "mskstab/stability/linearization.hpp"
#include "mskstab/stability/lk_conditions.hpp"
#include "mskstab/stability/roots.hpp"

namespace mskstab::design {

void TuningOptions::validate() const {
  auto range = [](double lo, double hi, const char* key, const char* unit) {
    require(std::isfinite(lo) && std::isfinite(hi) && lo > 0 && hi > lo,
            "Invalid design: design.{} = [{}, {}] {}; it must satisfy 0 < min < max.", key, lo, hi, unit);
  };
  range(kp_min, kp_max, "kp_bounds", "N/m");
  range(kv_min, kv_max, "kv_bounds", "N s/m");
  range(gamma_min, gamma_max, "gamma_bounds", "N");
  require(std::isfinite(k_e_min) && std::isfinite(k_e_max) && k_e_max > k_e_min,
          "Invalid design: design.k_e_bounds = [{}, {}] N; it must satisfy min < max.", k_e_min, k_e_max);
  require(settle_eps > 0, "Invalid design: design.settle_eps = {} m; it must be > 0.", settle_eps);
  require(settle_margin >= 0 && settle_margin < 0.5, "Invalid design: design.settle_margin = {}; it must lie in [0, 0.5).", settle_margin);
  require(peak_max > 0, "Invalid design: design.peak_max = {} N; it must be > 0.", peak_max);
  require(settling_max > 0, "Invalid design: design.settling_max = {} s; it must be > 0.", settling_max);
  require(weight_time >= 0 && weight_peak >= 0 && weight_time + weight_peak > 0,
          "Invalid design: design.weights = [{}, {}]; they must be >= 0, not both 0.", weight_time, weight_peak);
  require(decay_margin >= 0, "Invalid design: design.decay_margin = {} 1/s; it must be >= 0.", decay_margin);
  require(step > 0, "Invalid design: design.step = {} s; it must be > 0.", step);
  require(solver == "nlopt" || solver == "ipopt", "Invalid design: design.solver = \"{}\"; it must be \"nlopt\" or \"ipopt\".", solver);
  require(nlopt.max_evaluations >= 1 && nlopt.local_evaluations >= 0,
          "Invalid design: design.max_evaluations = {}, design.local_evaluations = {}; they must be >= 1 and >= 0.",
          nlopt.max_evaluations, nlopt.local_evaluations);
  nlopt.validate();
  require(pareto_points >= 2, "Invalid design: design.pareto_points = {}; it must be >= 2.", pareto_points);
  require(pareto_peak_min > 0 && pareto_peak_max > pareto_peak_min,
          "Invalid design: design.pareto_peak_range = [{}, {}] N; it must satisfy 0 < min < max.", pareto_peak_min, pareto_peak_max);
  for (std::size_t i = 0; i < scenarios.size(); ++i)
    require(scenarios[i].delay >= 0, "Invalid design: design.scenario[{}].delay = {} s; it must be >= 0.", i + 1, scenarios[i].delay);
}

void ForceDesignOptions::validate() const {
  require(v_min >= 0, "Invalid design: design.force.v_min = {} N; it must be >= 0.", v_min);
  require(kappa > 0, "Invalid design: design.force.kappa = {} N m/rad; it must be > 0.", kappa);
  require(k_bound > 0, "Invalid design: design.force.k_bound = {} N; it must be > 0.", k_bound);
  require(solver == "ipopt" || solver == "nlopt", "Invalid design: design.force.solver = \"{}\"; it must be \"ipopt\" or \"nlopt\".", solver);
}

std::vector<std::string> variable_names(const TuningOptions& o) {
  switch (o.variables) {
    case Variables::Uniform: return {"kp", "kv", "gamma"};
    case Variables::Diagonal: return {"kp1", "kp2", "kv1", "kv2", "gamma"};
    case Variables::Force: return {"kp", "kv", "k_e1", "k_e2", "k_e3", "k_e4", "k_e5", "k_e6"};
  }
  return {};
}

control::Gains decode(const TuningOptions& o, const Vector& x) {
  control::Gains g;
  switch (o.variables) {
    case Variables::Uniform:
      g.kp = Vec2::Constant(x[0]);
      g.kv = Vec2::Constant(x[1]);
      g.gamma = x[2];
      break;
    case Variables::Diagonal:
      g.kp = Vec2(x[0], x[1]);
      g.kv = Vec2(x[2], x[3]);
      g.gamma = x[4];
      break;
    case Variables::Force: {
      g.kp = Vec2::Constant(x[0]);
      g.kv = Vec2::Constant(x[1]);
      Vec6 k;
      for (int i = 0; i < 6; ++i) k[i] = x[2 + i];
      g.k_e = k;
      g.gamma = k.mean();
      break;
    }
  }
  return g;
}

Vector paper_start(const TuningOptions& o, const io::Config& c) {
  const control::Gains& g = c.controller.fbff;
  Vector x;
  switch (o.variables) {
    case Variables::Uniform: x = {g.kp[0], g.kv[0], g.gamma}; break;
    case Variables::Diagonal: x = {g.kp[0], g.kp[1], g.kv[0], g.kv[1], g.gamma}; break;
    case Variables::Force: {
      x = {g.kp[0], g.kv[0]};
      const Vec6 k = g.feedforward_vector();
      for (int i = 0; i < 6; ++i) x.push_back(k[i]);
      break;
    }
  }
  return x;
}

Tuner::Tuner(const io::Config& base, TuningOptions options) : base_(base), o_(std::move(options)) {
  o_.validate();
  base_.controller.kind = control::ControllerKind::FbFf;
  base_.solver.dde.method = o_.method;
  base_.solver.dde.step = std::min(o_.step, base_.controller.delay > 0 ? base_.controller.delay : o_.step);
  scenarios_ = o_.scenarios;
  if (scenarios_.empty()) scenarios_.push_back({base.scenario.x0, base.scenario.x_d, base.controller.delay});
}

DesignPoint Tuner::evaluate(const Vector& x) {
  for (const auto& [cx, p] : cache_)
    if (cx == x) return p;
  DesignPoint d;
  d.gains = decode(o_, x);
  const double tf = base_.scenario.t_final;
  bool first = true;
  double sum_ts = 0;
  int rank_status = -1;
  for (const auto& sc : scenarios_) {
    io::Config c = base_;
    c.controller.fbff = d.gains;
    c.controller.delay = sc.delay;
    c.scenario.x0 = sc.x0;
    c.scenario.x_d = sc.x_d;
    if (sc.delay > 0) c.solver.dde.step = std::min(c.solver.dde.step, sc.delay);
    simulation::Scenario s;
    try {
      s = io::build_scenario(c);
    } catch (const InputError& e) {
      d.valid = false;
      d.reason = e.what();
      d.status = "invalid";
      d.settling_time = 3 * tf;
      d.peak_tension = d.smooth_peak = 1e4;
      d.min_demanded_tension = d.smooth_min = -1e3;
      d.spectral_abscissa = 10;
      break;
    }
    ++simulations_;
    const simulation::Outcome out = sim_.run(s);
    if (progress) {
      const double now = std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
      if (now - last_report_ > 1.0) { last_report_ = now; progress(simulations_); }
    }
    // Penalised settling time: t_f plus the residual error for a run that does not settle (so the
    // optimiser sees a slope), 3 t_f for a diverged one.
    const double band = o_.settle_eps * (1 - o_.settle_margin);
    const auto ts = simulation::settling_time(s.model.arm, sim_.history(), sc.x_d, band);
    double t = ts ? *ts : tf * (1 + std::min(out.max_error_last_half_second / band, 100.0) / 100);
    if (out.status == simulation::Status::Diverged) t = 3 * tf;
    // Smooth criteria from the stored points (for Ipopt): ITSE, p-norm max and soft min of tension.
    double itse = 0, pmax = 0, smin = 0;
    {
      const auto& pts = sim_.history().points();
      // Conservative smooth bounds: the p-norm of the sum bounds the maximum from above (by at most
      // a factor count^(1/p), 1.8 % here), the soft minimum of the sum bounds the minimum from below.
      const double p = 400, beta = 0.5;
      double acc_max = 0, acc_min = 0;
      for (std::size_t k = 1; k < pts.size(); ++k) {
        const double dt = pts[k].t - pts[k - 1].t;
        if (dt <= 0) continue;
        const Vec2 e = model::end_point(s.model.arm, Vec2(pts[k].y[0], pts[k].y[1])) - sc.x_d;
        itse += pts[k].t * e.squaredNorm() * dt;
      }
      const auto samples = sim_.sample(s, 0.01);
      double top = 1e-9, bottom = 1e300;
      for (const auto& smp : samples) { top = std::max(top, smp.alpha.maxCoeff()); bottom = std::min(bottom, smp.alpha.minCoeff()); }
      for (const auto& smp : samples)
        for (int i = 0; i < 6; ++i) {
          acc_max += std::pow(std::max(smp.alpha[i], 0.0) / top, p);  // scaled by the maximum: no overflow
          acc_min += std::exp(-beta * (smp.alpha[i] - bottom));
        }
      pmax = top * std::pow(acc_max, 1 / p);
      smin = bottom - std::log(acc_min) / beta;
      if (out.status == simulation::Status::Diverged) itse = 1e3;
    }
    const stability::LinearDelaySystem lin = stability::linearize(s.model, s.controller);
    // Certified: a search that cannot prove its abscissa counts as violating any decay margin.
    constexpr double kUnprovenAbscissa = 10;  // [1/s], as for rejected gains
    const double sa = std::min(stability::characteristic_roots(lin, base_.analysis.roots).abscissa_upper_bound(), kUnprovenAbscissa);
    const stability::LkResult lk = stability::lk_conditions(stability::lk_point(s.model, s.controller.theta_d),
                                                            {d.gains.kp, d.gains.kv}, std::max(sc.delay, 1e-9));
    const int rank = out.status == simulation::Status::Settled ? 0 : out.status == simulation::Status::NotSettled ? 1 : 2;
    if (rank > rank_status) { rank_status = rank; d.status = simulation::to_string(out.status); }
    auto worse = [&](double& acc, double v, bool larger_is_worse) {
      if (first) acc = v;
      else if (o_.worst_case) acc = larger_is_worse ? std::max(acc, v) : std::min(acc, v);
      else acc += v;
    };
    worse(d.peak_tension, out.peak_tension, true);
    worse(d.min_demanded_tension, out.min_demanded_tension, false);
    worse(d.spectral_abscissa, sa, true);
    worse(d.itse, itse, true);
    worse(d.smooth_peak, pmax, true);
    worse(d.smooth_min, smin, false);
    worse(d.c26, lk.c26, false);
    worse(d.c27, lk.c27, false);
    sum_ts += t;
    d.settling_time = first ? t : std::max(d.settling_time, t);
    if (first) { d.settling_time_1mm = out.settling_time_1mm; d.settling_time_5mm = out.settling_time_5mm; }
    first = false;
  }
  if (d.valid && !o_.worst_case) {
    const double n = static_cast<double>(scenarios_.size());
    d.settling_time = sum_ts / n;
    for (double* v : {&d.peak_tension, &d.min_demanded_tension, &d.spectral_abscissa, &d.itse, &d.smooth_peak,
                      &d.smooth_min, &d.c26, &d.c27})
      *v /= n;
  }
  cache_.emplace_back(x, d);
  if (cache_.size() > 64) cache_.erase(cache_.begin());
  return d;
}

Problem Tuner::problem() {
  Problem p;
  p.names = variable_names(o_);
  const bool smooth = o_.solver == "ipopt";
  switch (o_.variables) {
    case Variables::Uniform:
      p.lower = {o_.kp_min, o_.kv_min, o_.gamma_min};
      p.upper = {o_.kp_max, o_.kv_max, o_.gamma_max};
      break;
    case Variables::Diagonal:
      p.lower = {o_.kp_min, o_.kp_min, o_.kv_min, o_.kv_min, o_.gamma_min};
      p.upper = {o_.kp_max, o_.kp_max, o_.kv_max, o_.kv_max, o_.gamma_max};
      break;
    case Variables::Force:
      p.lower = {o_.kp_min, o_.kv_min};
      p.upper = {o_.kp_max, o_.kv_max};
      for (int i = 0; i < 6; ++i) { p.lower.push_back(o_.k_e_min); p.upper.push_back(o_.k_e_max); }
      break;
  }
  p.start = paper_start(o_, base_);
  for (std::size_t i = 0; i < p.start.size(); ++i) p.start[i] = std::clamp(p.start[i], p.lower[i], p.upper[i]);
  const double tf = base_.scenario.t_final;
  // Criterion: the simulated one for NLopt, a smooth stand-in for Ipopt (ITSE for settling,
  // the p-norm maximum for peak tension).
  p.objective = [this, smooth, tf](const Vector& x) {
    const DesignPoint d = evaluate(x);
    const double time = smooth ? d.itse / 1e-3 : d.settling_time / tf;
    const double peak = (smooth ? d.smooth_peak : d.peak_tension) / 100.0;
    switch (o_.criterion) {
      case Criterion::Settling: return time;
      case Criterion::Peak: return peak;
      case Criterion::Weighted: return o_.weight_time * time + o_.weight_peak * peak;
    }
    return time;
  };
  std::vector<std::function<double(const DesignPoint&)>> g;
  if (o_.criterion == Criterion::Settling && std::isfinite(o_.peak_max)) {
    p.constraint_names.push_back("peak_tension <= peak_max");
    g.push_back([this, smooth](const DesignPoint& d) { return ((smooth ? d.smooth_peak : d.peak_tension) - o_.peak_max) / o_.peak_max; });
  }
  if (o_.criterion == Criterion::Peak && std::isfinite(o_.settling_max)) {
    p.constraint_names.push_back("settling_time <= settling_max");
    g.push_back([this](const DesignPoint& d) { return (d.settling_time - o_.settling_max) / o_.settling_max; });
  }
  if (o_.no_clamp) {
    p.constraint_names.push_back("demanded tension >= clamp_margin");
    g.push_back([this, smooth](const DesignPoint& d) { return (o_.clamp_margin - (smooth ? d.smooth_min : d.min_demanded_tension)) / 100.0; });
  }
  if (o_.stability) {
    p.constraint_names.push_back("spectral_abscissa <= -decay_margin");
    g.push_back([this](const DesignPoint& d) { return d.spectral_abscissa + o_.decay_margin; });
  }
  if (o_.lk_at_target) {
    p.constraint_names.push_back("c26 > 0");
    g.push_back([](const DesignPoint& d) { return -d.c26 / 10.0; });
    p.constraint_names.push_back("c27 > 0");
    g.push_back([](const DesignPoint& d) { return -d.c27 / 10.0; });
  }
  p.constraints = [this, g](const Vector& x, Vector& out) {
    const DesignPoint d = evaluate(x);
    out.resize(g.size());
    for (std::size_t i = 0; i < g.size(); ++i) out[i] = g[i](d);
  };
  return p;
}

SolverSummary Tuner::solve() {
  const Problem p = problem();
  return o_.solver == "ipopt" ? solve_ipopt(p, o_.ipopt) : solve_nlopt(p, o_.nlopt);
}

// ---- internal-force design ------------------------------------------------------------------

namespace {

struct ForceTarget {
  Mat6 N;                    // I - W+ W at the target
  std::array<Mat2, 6> G;     // K_ff = sum_j k_j G_j (K_ff is linear in k_e)
};

double det2(const Mat2& a, const Mat2& b) {  // bilinear: det(a + b) - det(a) - det(b)
  return a(0, 0) * b(1, 1) + b(0, 0) * a(1, 1) - a(0, 1) * b(1, 0) - b(0, 1) * a(1, 0);
}

std::vector<ForceTarget> force_targets(const model::ArmModel& m, const std::vector<Vec2>& thetas) {
  std::vector<ForceTarget> out;
  for (const Vec2& th : thetas) {
    ForceTarget t;
    const model::MuscleKinematics k = model::muscle_kinematics(m.muscles, th);
    t.N = Mat6::Identity() - model::pseudo_inverse(k.W) * k.W;  // (8)
    for (int j = 0; j < 6; ++j) {
      t.G[j].setZero();
      for (int i = 0; i < 6; ++i) t.G[j] += t.N(i, j) * k.q_hessian[i];  // Hessian of P = sum_i v_i d2q_i
    }
    out.push_back(t);
  }
  return out;
}

Mat2 stiffness(const ForceTarget& t, const Vec6& k) {
  Mat2 K = Mat2::Zero();
  for (int j = 0; j < 6; ++j) K += k[j] * t.G[j];
  return K;
}

Vec6 to_vec6(const Vector& x) { Vec6 v; for (int i = 0; i < 6; ++i) v[i] = x[i]; return v; }

}  // namespace

Problem force_problem(const model::ArmModel& m, const std::vector<Vec2>& thetas, const ForceDesignOptions& o) {
  o.validate();
  const auto T = std::make_shared<std::vector<ForceTarget>>(force_targets(m, thetas));
  Problem p;
  p.names = {"k_e1", "k_e2", "k_e3", "k_e4", "k_e5", "k_e6"};
  p.lower.assign(6, -o.k_bound);
  p.upper.assign(6, o.k_bound);
  // Start: the least uniform k_e meeting the constraints, times 1.2 (feasible when it exists).
  p.start.assign(6, 1.0);
  Vec6 c = Vec6::Zero();  // objective sum_t 1^T N_t k
  for (const auto& t : *T) c += t.N.transpose() * Vec6::Ones();
  p.objective = [c](const Vector& x) { return c.dot(to_vec6(x)); };
  p.objective_gradient = [c](const Vector&, Vector& g) { g.assign(c.data(), c.data() + 6); };
  for (std::size_t t = 0; t < T->size(); ++t) {
    for (int i = 0; i < 6; ++i) p.constraint_names.push_back(fmt::format("target {}: v_d[{}] >= v_min", t + 1, i + 1));
    p.constraint_names.push_back(fmt::format("target {}: trace(K_ff) >= 2 kappa", t + 1));
    p.constraint_names.push_back(fmt::format("target {}: det(K_ff - kappa I) >= 0", t + 1));
  }
  const double vmin = o.v_min, kappa = o.kappa;
  p.constraints = [T, vmin, kappa](const Vector& x, Vector& g) {
    const Vec6 k = to_vec6(x);
    g.clear();
    for (const auto& t : *T) {
      const Vec6 v = t.N * k;
      for (int i = 0; i < 6; ++i) g.push_back(vmin - v[i]);
      const Mat2 A = stiffness(t, k) - kappa * Mat2::Identity();
      g.push_back(-A.trace());
      g.push_back(-A.determinant());
    }
  };
  p.constraint_jacobian = [T, kappa](const Vector& x, std::vector<Vector>& J) {
    const Vec6 k = to_vec6(x);
    J.clear();
    for (const auto& t : *T) {
      for (int i = 0; i < 6; ++i) {
        Vector row(6);
        for (int j = 0; j < 6; ++j) row[j] = -t.N(i, j);
        J.push_back(row);
      }
      const Mat2 A = stiffness(t, k) - kappa * Mat2::Identity();
      Vector tr(6), det(6);
      for (int j = 0; j < 6; ++j) {
        tr[j] = -t.G[j].trace();
        det[j] = -det2(A, t.G[j]);  // d det(A) = det2(A, dA)
      }
      J.push_back(tr);
      J.push_back(det);
    }
  };
  p.lagrangian_hessian = [T](const Vector&, double, const Vector& lambda, Vector& H) {
    H.assign(36, 0.0);  // objective and v, trace constraints are linear; -det is quadratic
    for (std::size_t t = 0; t < T->size(); ++t) {
      const double l = lambda[t * 8 + 7];
      for (int a = 0; a < 6; ++a)
        for (int b = 0; b < 6; ++b) H[a * 6 + b] += -l * det2((*T)[t].G[a], (*T)[t].G[b]);
    }
  };
  // Least uniform gamma: v = gamma N 1 >= v_min and gamma lmin(K(1)) >= kappa.
  double gamma = 0;
  for (const auto& t : *T) {
    const Vec6 v1 = t.N * Vec6::Ones();
    const double lmin = Eigen::SelfAdjointEigenSolver<Mat2>(stiffness(t, Vec6::Ones())).eigenvalues()[0];
    gamma = std::max({gamma, v1.minCoeff() > 0 ? vmin / v1.minCoeff() : 1e300, lmin > 0 ? kappa / lmin : 1e300});
  }
  if (gamma < 1e300) p.start.assign(6, 1.2 * gamma);
  return p;
}

ForceDesign design_force(const model::ArmModel& m, const std::vector<Vec2>& thetas, const ForceDesignOptions& o) {
  const Problem p = force_problem(m, thetas, o);
  ForceDesign d;
  if (o.solver == "ipopt") {
    IpoptOptions io;
    io.exact_hessian = true;
    io.tol = 1e-10;
    d.summary = solve_ipopt(p, io);
  } else {
    NloptOptions no;
    no.algorithm = "";
    no.local_algorithm = "LD_SLSQP";  // exact gradients of the force problem
    no.local_evaluations = 2000;
    no.xtol_rel = 1e-12;
    no.constraint_tol = 1e-9;
    d.summary = solve_nlopt(p, no);
  }
  d.k_e = to_vec6(d.summary.x);
  const auto T = force_targets(m, thetas);
  double gamma = 0, uniform_sum = 0;
  for (const auto& t : T) {
    const Vec6 v = t.N * d.k_e;
    d.v_d.push_back(v);
    d.total_force += v.sum();
    d.stiffness_eigenvalues.push_back(Eigen::SelfAdjointEigenSolver<Mat2>(stiffness(t, d.k_e)).eigenvalues());
    const Vec6 v1 = t.N * Vec6::Ones();
    const double lmin = Eigen::SelfAdjointEigenSolver<Mat2>(stiffness(t, Vec6::Ones())).eigenvalues()[0];
    gamma = std::max({gamma, v1.minCoeff() > 0 ? o.v_min / v1.minCoeff() : INFINITY, lmin > 0 ? o.kappa / lmin : INFINITY});
    uniform_sum += v1.sum();
  }
  d.uniform_gamma = gamma;
  d.uniform_total_force = gamma * uniform_sum;
  return d;
}

}  // namespace mskstab::design
