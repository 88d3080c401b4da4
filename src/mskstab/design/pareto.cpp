#include "mskstab/design/pareto.hpp"

#include <chrono>

#include <fmt/format.h>

namespace mskstab::design {

std::string progress_line(const ParetoPoint& p, std::size_t index, std::size_t count, double seconds) {
  return fmt::format("[{}/{}] P_max = {:.1f} N: t_s(1 mm) = {} s, peak {:.1f} N ({:.1f} s)", index + 1, count, p.peak_max,
                     p.outcome.settling_time_1mm ? fmt::format("{:.4f}", *p.outcome.settling_time_1mm) : "-",
                     p.outcome.peak_tension, seconds);
}

ParetoFront pareto_front(const scenario::Setup& setup, const TuningOptions& o, const stability::RootOptions& roots,
                         const std::function<void(std::size_t, const ParetoPoint&, double)>& progress) {
  const auto t0 = std::chrono::steady_clock::now();
  auto elapsed = [&] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(); };
  scenario::build_scenario(setup);
  o.validate();
  ParetoFront f;
  Vector start;
  for (int i = 0; i < o.pareto_points; ++i) {
    TuningOptions ti = o;
    ti.variables = Variables::Uniform;
    ti.criterion = Criterion::Settling;
    ti.peak_max = o.pareto_peak_min + (o.pareto_peak_max - o.pareto_peak_min) * i / (o.pareto_points - 1);
    ti.solver = Solver::Nlopt;
    Tuner tuner(setup, ti, roots);
    Problem p = tuner.problem();
    if (!start.empty()) p.start = start;  // warm start from the previous feasible point
    const SolverSummary s = solve_nlopt(p, ti.nlopt);
    f.simulations += tuner.simulations();
    const DesignPoint d = tuner.evaluate(s.x);
    if (s.feasible) start = s.x;
    ParetoPoint pt{ti.peak_max, s.x, d.gains, s.feasible, s.termination, resimulate(setup, d.gains)};
    if (progress) progress(static_cast<std::size_t>(i), pt, elapsed());
    f.points.push_back(std::move(pt));
  }
  scenario::Setup ff = setup;
  ff.set_controller(control::ControllerKind::Ff);
  ff.solver.dde.method = simulation::Method::Dopri5;
  f.paper_fbff = resimulate(setup, setup.controller.fbff);
  f.paper_ff = simulation::simulate(scenario::build_scenario(ff));
  f.wall_time = elapsed();
  for (const ParetoPoint& p : f.points)
    f.at_or_below_paper =
        f.at_or_below_paper || (p.feasible && p.outcome.settling_time_1mm && f.paper_fbff.settling_time_1mm &&
                                p.outcome.peak_tension <= f.paper_fbff.peak_tension + 1e-9 &&
                                *p.outcome.settling_time_1mm <= *f.paper_fbff.settling_time_1mm);
  return f;
}

}  // namespace mskstab::design
