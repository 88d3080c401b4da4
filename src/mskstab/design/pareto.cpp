#include "mskstab/design/pareto.hpp"

#include <algorithm>
#include <array>
#include <chrono>
#include <cstdio>

#include <fmt/format.h>

#include "mskstab/error.hpp"
#include "mskstab/sweep/sweep.hpp"

namespace mskstab::design {

std::string progress_line(const ParetoPoint& p, std::size_t index, std::size_t count, double seconds) {
  return fmt::format("[{}/{}] P_max = {:.1f} N: t_s(1 mm) = {} s, peak {:.1f} N ({:.1f} s)", index + 1, count,
                     p.peak_max,
                     p.outcome.settling_time_1mm ? fmt::format("{:.4f}", *p.outcome.settling_time_1mm) : "-",
                     p.outcome.peak_tension, seconds);
}

namespace {

// The tuning of point i: least settling time with peak tension <= P_max(i).
TuningOptions point_options(const TuningOptions& o, int i) {
  TuningOptions ti = o;
  ti.variables = Variables::Uniform;
  ti.criterion = Criterion::Settling;
  ti.peak_max =
      o.pareto_peak_range.min + (o.pareto_peak_range.max - o.pareto_peak_range.min) * i / (o.pareto_points - 1);
  ti.solver = Solver::Nlopt;
  return ti;
}

// One independent point's solve as sent between processes (sweep::map): the solution and how the
// solver ended; every process then evaluates and re-simulates the solution itself.
struct Solved {
  static constexpr std::size_t kMaxVariables = 16;
  std::array<double, kMaxVariables> x{};
  std::size_t variables = 0, simulations = 0;
  bool feasible = false;
  SolverStatus status = SolverStatus::Failed;
  std::array<char, 64> termination{};  // NLopt's code, e.g. "NLOPT_XTOL_REACHED"
};

}  // namespace

ParetoFront pareto_front(const scenario::Setup& setup, const TuningOptions& o, const stability::RootOptions& roots,
                         const std::function<void(std::size_t, const ParetoPoint&, double)>& progress,
                         const sweep::SweepOptions& sweep) {
  const auto t0 = std::chrono::steady_clock::now();
  auto elapsed = [&] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(); };
  scenario::validate_scenario(setup);
  o.validate();
  const StopToken& stop = sweep.context.stop;
  ParetoFront f;
  auto add_point = [&](int i, Tuner& tuner, const Vector& x, bool feasible, SolverStatus status,
                       std::string termination) {
    const DesignPoint d = tuner.evaluate(x);
    ParetoPoint pt{tuner.options().peak_max,
                   x,
                   d.gains,
                   feasible,
                   status,
                   status == SolverStatus::ConvergedLocally,
                   std::move(termination),
                   resimulate(setup, d.gains, stop)};
    if (progress) progress(static_cast<std::size_t>(i), pt, elapsed());
    f.points.push_back(std::move(pt));
  };
  if (o.pareto_warm_start) {  // a chain: each point starts from the previous feasible one
    Vector start;
    for (int i = 0; i < o.pareto_points; ++i) {
      Tuner tuner(setup, point_options(o, i), roots, stop);
      Problem p = tuner.problem();
      if (!start.empty()) p.start = start;
      const SolverSummary s = solve_nlopt(p, tuner.options().nlopt);
      f.simulations += tuner.simulations();
      if (s.feasible) start = s.x;
      add_point(i, tuner, s.x, s.feasible, s.status, s.termination);
    }
  } else {  // independent points, each from the configured gains: shared between threads and processes
    const std::vector<Solved> solved = sweep::map<Solved>(
        static_cast<std::size_t>(o.pareto_points),
        [&](std::size_t i, unsigned) {
          Tuner tuner(setup, point_options(o, static_cast<int>(i)), roots, stop);
          const SolverSummary s = solve_nlopt(tuner.problem(), tuner.options().nlopt);
          Solved r;
          MSKSTAB_DEMAND(s.x.size() <= Solved::kMaxVariables);
          std::copy(s.x.begin(), s.x.end(), r.x.begin());
          r.variables = s.x.size();
          r.simulations = tuner.simulations();
          r.feasible = s.feasible;
          r.status = s.status;
          std::snprintf(r.termination.data(), r.termination.size(), "%s", s.termination.c_str());
          return r;
        },
        sweep::labelled(sweep, "pareto points"));
    for (int i = 0; i < o.pareto_points; ++i) {
      const Solved& r = solved[static_cast<std::size_t>(i)];
      Tuner tuner(setup, point_options(o, i), roots, stop);
      f.simulations += r.simulations;
      add_point(i, tuner, Vector(r.x.begin(), r.x.begin() + std::ptrdiff_t(r.variables)), r.feasible, r.status,
                r.termination.data());
    }
  }
  scenario::Setup ff = setup;
  ff.set_controller(control::ControllerKind::Ff);
  ff.solver.method = simulation::Method::Dopri5;
  f.paper_fbff = resimulate(setup, setup.controller.fbff, stop);
  f.paper_ff = scenario::simulate(ff, stop);
  f.wall_time = elapsed();
  for (const ParetoPoint& p : f.points)
    f.at_or_below_paper =
        f.at_or_below_paper || (p.feasible && p.outcome.settling_time_1mm && f.paper_fbff.settling_time_1mm &&
                                p.outcome.peak_tension <= f.paper_fbff.peak_tension + 1e-9 &&
                                *p.outcome.settling_time_1mm <= *f.paper_fbff.settling_time_1mm);
  return f;
}

}  // namespace mskstab::design
