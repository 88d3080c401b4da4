#include "mskstab/region/convergence.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

#include "mskstab/error.hpp"
#include "mskstab/simulation/batch_simulator.hpp"
#include "mskstab/stability/linearization.hpp"
#include "mskstab/stability/lk_conditions.hpp"
#include "mskstab/stability/maps.hpp"

namespace mskstab::region {

using simulation::Status;

void RegionOptions::validate() const {
  validate_fields(*this, "basin");
  require(min_spacing <= grid_spacing,
          "Invalid basin: basin.min_spacing = {} m; it must not exceed basin.grid_spacing = {} m.", min_spacing,
          grid_spacing);
  const double ratio = grid_spacing / min_spacing, k = std::round(std::log2(ratio));
  require(k <= 10 && std::abs(ratio - std::exp2(k)) <= 1e-9 * ratio,
          "Invalid basin: basin.grid_spacing / basin.min_spacing = {} / {} = {}; it must be a power of 2 "
          "(1, 2, 4, ..., 1024).",
          grid_spacing, min_spacing, ratio);
}

int RegionOptions::levels() const { return static_cast<int>(std::round(std::log2(grid_spacing / min_spacing))); }

std::vector<double> RegionOptions::delays(double configured) const {
  if (delay_points == 0) return {configured};
  if (delay_points == 1) return {delay_min};
  return stability::linspace(delay_min, delay_max, delay_points);
}

namespace {

// The setup a cell's run uses: the map's dopri5 tolerance, and an RK4 step that fits the delay
// (unused by dopri5, but checked against the delay).
scenario::Setup map_setup(const scenario::Setup& setup, const RegionOptions& o) {
  scenario::Setup s = setup;
  s.solver.dde.method = simulation::Method::Dopri5;
  s.solver.dde.abs_tol = s.solver.dde.rel_tol = o.tolerance;
  s.task.t_final = o.t_final;
  if (s.controller.delay > 0) s.solver.dde.step = std::min(s.solver.dde.step, s.controller.delay);
  return s;
}

// result(i, outcome of scenario(i)) for i in [0, n), on the sweep: kRunsPerTask runs to a task,
// in the SIMD lanes of one BatchSimulator per thread. Every run is bitwise the run alone, so the
// results depend neither on the threads nor on which runs share a batch.
template <class R, class MakeScenario, class Result>
std::vector<R> simulate_all(std::size_t n, MakeScenario&& scenario, Result&& result, const sweep::SweepOptions& sweep) {
  constexpr std::size_t kRunsPerTask = 64;
  struct Task {
    R r[kRunsPerTask];
  };
  std::vector<simulation::BatchSimulator> sims(sweep::thread_count(sweep));
  const std::vector<Task> tasks = sweep::map<Task>(
      (n + kRunsPerTask - 1) / kRunsPerTask,
      [&](std::size_t q, unsigned w) {
        const std::size_t b = q * kRunsPerTask, e = std::min(n, b + kRunsPerTask);
        std::vector<simulation::Scenario> scenarios;
        scenarios.reserve(e - b);
        for (std::size_t i = b; i < e; ++i) scenarios.push_back(scenario(i));
        std::vector<simulation::Outcome> outcomes(scenarios.size());
        sims[w].run(scenarios, outcomes);
        Task t{};
        for (std::size_t i = b; i < e; ++i) t.r[i - b] = result(i, outcomes[i - b]);
        return t;
      },
      sweep);
  std::vector<R> out(n);
  for (std::size_t i = 0; i < n; ++i) out[i] = tasks[i / kRunsPerTask].r[i % kRunsPerTask];
  return out;
}

Cell to_cell(const Vec2& x, const simulation::Outcome& out) {
  Cell c;
  c.x = x;
  c.status = out.status;
  c.simulated = true;
  c.settling_time_1mm = out.settling_time_1mm;
  c.settling_time_5mm = out.settling_time_5mm;
  c.peak_tension = out.peak_tension;
  c.clamp_active_fraction = out.clamp_active_fraction;
  c.final_error = out.final_error;
  c.max_error_last_half_second = out.max_error_last_half_second;
  return c;
}

std::optional<Quantiles> quantiles(std::vector<double> v) {
  if (v.empty()) return std::nullopt;
  std::sort(v.begin(), v.end());
  auto q = [&](double p) { return v[static_cast<std::size_t>(std::floor(p * double(v.size() - 1)))]; };
  return Quantiles{q(0.1), q(0.5), q(0.9), v.back()};
}

// The square lattice of the finest grid, nodes (i h, j h) for i, j in [-n, n] (the lk-map grid of
// spacing h), with the coarse grid at every 2^levels-th node.
struct Lattice {
  double h;
  int n;
  int side() const { return 2 * n + 1; }
  bool inside(int i, int j) const { return std::abs(i) <= n && std::abs(j) <= n; }
  std::size_t index(int i, int j) const { return std::size_t(j + n) * std::size_t(side()) + std::size_t(i + n); }
  Vec2 x(int i, int j) const { return Vec2(i * h, j * h); }
};

enum class Node : unsigned char { Outside, Unknown, Simulated, Inferred };

class MapBuilder {
 public:
  MapBuilder(const scenario::Setup& setup, const RegionOptions& o, const sweep::SweepOptions& sweep)
      : setup_(map_setup(setup, o)), o_(o), sweep_(sweep), model_(scenario::build_model(setup_)),
        base_(scenario::build_scenario(setup_, model_)) {
    const auto& arm = setup_.arm;
    stability::require_grid(arm, o.min_spacing, "basin.min_spacing");
    lattice_ = {o.min_spacing, static_cast<int>(std::floor((arm.L1 + arm.L2) / o.min_spacing))};
    const std::size_t size = std::size_t(lattice_.side()) * std::size_t(lattice_.side());
    node_.assign(size, Node::Outside);
    theta_.assign(size, Vec2::Zero());
    cells_.assign(size, Cell{});
    // The nodes in the workspace: the lk-map grid of the finest spacing.
    for (const stability::WorkspacePoint& p : stability::workspace_grid(arm, o.min_spacing, o.singular_band,
                                                                        setup_.task.branch)) {
      if (o.over == Over::Targets && !controller_exists(p.x)) {
        ++excluded_;
        continue;
      }
      const std::size_t k = lattice_.index(static_cast<int>(std::lround(p.x[0] / o.min_spacing)),
                                           static_cast<int>(std::lround(p.x[1] / o.min_spacing)));
      node_[k] = Node::Unknown;
      theta_[k] = p.theta;
    }
  }

  Map build() {
    const int S = 1 << o_.levels();
    const int m = (lattice_.n + S - 1) / S;  // coarse cells cover [-m S, m S]^2
    std::vector<std::size_t> first;
    for (int j = -m * S; j <= m * S; j += S)
      for (int i = -m * S; i <= m * S; i += S)
        if (valid(i, j)) first.push_back(lattice_.index(i, j));
    require(!first.empty(),
            "Invalid basin: basin.grid_spacing = {} m gives no grid point in the workspace outside the singular band "
            "basin.singular_band = {}; make it smaller.",
            o_.grid_spacing, o_.singular_band);
    simulate(first);
    std::vector<std::array<int, 2>> cells;
    for (int b = -m * S; b < m * S; b += S)
      for (int a = -m * S; a < m * S; a += S) cells.push_back({a, b});
    struct Uniform {
      int a, b, s;
      Status status;
    };
    std::vector<Uniform> uniform;
    for (int s = S; s >= 1 && !cells.empty(); s /= 2) {
      std::vector<std::array<int, 2>> next;
      std::vector<std::size_t> batch;
      for (const auto& [a, b] : cells) {
        if (!any_valid(a, b, s)) continue;
        const std::array<std::array<int, 2>, 4> corners{{{a, b}, {a + s, b}, {a, b + s}, {a + s, b + s}}};
        bool agree = all_valid(a, b, s);  // a cell cut by the edge of the workspace or the band is refined
        for (const auto& [i, j] : corners)
          agree = agree && cells_[lattice_.index(i, j)].status == cells_[lattice_.index(a, b)].status &&
                  !marginal(cells_[lattice_.index(i, j)]);
        if (agree) {
          uniform.push_back({a, b, s, cells_[lattice_.index(a, b)].status});
          continue;
        }
        if (s == 1) continue;  // every node of the cell is a corner
        const int h = s / 2;
        for (const auto& [i, j] : {std::array<int, 2>{a + h, b}, {a, b + h}, {a + h, b + h}, {a + s, b + h}, {a + h, b + s}})
          if (valid(i, j) && node_[lattice_.index(i, j)] == Node::Unknown) batch.push_back(lattice_.index(i, j));
        for (const auto& [i, j] : {std::array<int, 2>{a, b}, {a + h, b}, {a, b + h}, {a + h, b + h}}) next.push_back({i, j});
      }
      simulate(batch);
      cells = std::move(next);
    }
    // The nodes of a uniform cell take its corners' status.
    for (const Uniform& u : uniform)
      for (int j = u.b; j <= u.b + u.s; ++j)
        for (int i = u.a; i <= u.a + u.s; ++i)
          if (valid(i, j) && node_[lattice_.index(i, j)] == Node::Unknown) {
            const std::size_t k = lattice_.index(i, j);
            node_[k] = Node::Inferred;
            cells_[k].x = lattice_.x(i, j);
            cells_[k].status = u.status;
          }
    return collect();
  }

 private:
  bool valid(int i, int j) const { return lattice_.inside(i, j) && node_[lattice_.index(i, j)] != Node::Outside; }
  // Status is "final error <= settle_eps" (or divergence): a corner whose final error is within a
  // factor kMarginal of the band may have neighbours of the other status inside the cell.
  static constexpr double kMarginal = 4;
  bool marginal(const Cell& c) const {
    const double eps = setup_.solver.settle_eps;
    return c.status != Status::Diverged && c.final_error > eps / kMarginal && c.final_error < eps * kMarginal;
  }
  bool any_valid(int a, int b, int s) const {
    for (int j = b; j <= b + s; ++j)
      for (int i = a; i <= a + s; ++i)
        if (valid(i, j)) return true;
    return false;
  }
  bool all_valid(int a, int b, int s) const {
    for (int j = b; j <= b + s; ++j)
      for (int i = a; i <= a + s; ++i)
        if (!valid(i, j)) return false;
    return true;
  }

  // Runs the nodes' simulations (each into its own slot: the map does not depend on the threads
  // or on which runs share a batch).
  void simulate(std::vector<std::size_t> nodes) {
    std::sort(nodes.begin(), nodes.end());
    nodes.erase(std::unique(nodes.begin(), nodes.end()), nodes.end());
    if (nodes.empty()) return;
    const std::vector<Cell> runs = simulate_all<Cell>(
        nodes.size(), [&](std::size_t q) { return scenario_of(point(nodes[q]), theta_[nodes[q]]); },
        [&](std::size_t q, const simulation::Outcome& out) { return to_cell(point(nodes[q]), out); }, sweep_);
    for (std::size_t q = 0; q < nodes.size(); ++q) {
      cells_[nodes[q]] = runs[q];
      node_[nodes[q]] = Node::Simulated;
    }
    simulations_ += nodes.size();
  }
  // The end point of lattice node k.
  Vec2 point(std::size_t k) const {
    const int side = lattice_.side();
    return lattice_.x(int(k % side) - lattice_.n, int(k / side) - lattice_.n);
  }

  // A target where the feedforward of the configured gains gives v_d <= 0 (or W is rank-deficient)
  // has no controller (12)-(13): it is left out of a map over targets, and counted.
  bool controller_exists(const Vec2& x_d) const {
    try {
      control::make_controller(model_, setup_.controller, x_d, setup_.task.branch);
      return true;
    } catch (const InputError&) {
      return false;
    }
  }

  simulation::Scenario scenario_of(const Vec2& x, const Vec2& theta) const {
    if (o_.over == Over::Targets) return scenario::build_scenario(scenario::Setup(setup_).set_target(x), model_);
    simulation::Scenario sc = base_;
    sc.x0 = x;
    sc.theta0 = theta;
    return sc;
  }

  Map collect() const {
    Map map;
    map.over = o_.over;
    map.delay = setup_.controller.delay;
    map.fixed_end = o_.over == Over::Starts ? setup_.task.x_d : setup_.task.x0;
    map.spacing = o_.min_spacing;
    map.simulations = simulations_;
    map.excluded_targets = excluded_;
    map.lk_defined = setup_.controller.kind != control::ControllerKind::Ff && setup_.controller.delay > 0;
    std::optional<stability::LkGains> lk_gains;
    if (map.lk_defined) {
      const control::Gains& g = setup_.controller.feedback_gains();
      lk_gains = stability::LkGains{g.kp, g.kv};
    }
    std::vector<double> ts, peaks;
    const int side = lattice_.side(), S = 1 << o_.levels();  // the first grid: every S-th node
    double nearest = std::numeric_limits<double>::infinity();
    for (std::size_t k = 0; k < node_.size(); ++k) {
      if (node_[k] != Node::Simulated && node_[k] != Node::Inferred) continue;
      Cell c = cells_[k];
      if (lk_gains) {
        const auto r = stability::lk_conditions_worst_case(model_, theta_[k], 0, *lk_gains, map.delay);
        c.lk = r.c26 > 0 && r.c27 > 0;
      }
      map.cells.push_back(c);
      switch (c.status) {
        case Status::Settled: ++map.counts.settled; break;
        case Status::NotSettled: ++map.counts.not_settled; break;
        case Status::Diverged: ++map.counts.diverged; break;
      }
      if (c.status != Status::Settled) nearest = std::min(nearest, (c.x - map.fixed_end).norm());
      // Quantiles over the first grid's nodes: an even sample of the region, where the refined
      // nodes crowd its boundary.
      const bool coarse = (int(k % side) - lattice_.n) % S == 0 && (int(k / side) - lattice_.n) % S == 0;
      if (coarse && c.simulated && c.status == Status::Settled) {
        if (c.settling_time_1mm) ts.push_back(*c.settling_time_1mm);
        peaks.push_back(c.peak_tension);
      }
    }
    if (std::isfinite(nearest)) map.all_settled_radius = nearest;
    map.settling_time_1mm = quantiles(ts);
    map.peak_tension = quantiles(peaks);
    return map;
  }

  scenario::Setup setup_;
  RegionOptions o_;
  sweep::SweepOptions sweep_;
  model::ArmModel model_;
  simulation::Scenario base_;
  Lattice lattice_{};
  std::vector<Node> node_;
  std::vector<Vec2> theta_;
  std::vector<Cell> cells_;
  std::size_t simulations_ = 0, excluded_ = 0;
};

}  // namespace

bool Map::all_settle_within(double radius) const {
  if (radius <= 0) return counts.settled == counts.total();
  return !all_settled_radius || *all_settled_radius > radius;
}

simulation::Scenario cell_scenario(const scenario::Setup& setup, const RegionOptions& o, const Vec2& x) {
  scenario::Setup s = map_setup(setup, o);
  if (o.over == Over::Starts)
    s.set_start(x);
  else
    s.set_target(x);
  return scenario::build_scenario(s);
}

Map convergence_map(const scenario::Setup& setup, const RegionOptions& options, const sweep::SweepOptions& sweep) {
  options.validate();
  return MapBuilder(setup, options, sweep).build();
}

DelaySweep delay_sweep(const scenario::Setup& setup, const RegionOptions& o, const sweep::SweepOptions& sweep) {
  o.validate();
  DelaySweep d;
  d.region_radius = o.region_radius;
  d.margin_resolution = o.margin_resolution;
  const std::vector<double> delays = o.delays(setup.controller.delay);
  auto map_at = [&](double T) { return convergence_map(scenario::Setup(setup).set_delay(T), o, sweep); };
  for (double T : delays) d.maps.push_back(map_at(T));
  std::optional<std::size_t> lo;  // the largest delay of the sweep at which every cell settles
  for (std::size_t i = 0; i < d.maps.size(); ++i)
    if (d.maps[i].all_settle_within(o.region_radius)) lo = i;
  if (!lo) return d;
  for (std::size_t i = 0; i < *lo; ++i) d.non_monotone = d.non_monotone || !d.maps[i].all_settle_within(o.region_radius);
  if (*lo + 1 == d.maps.size()) {
    d.regional_delay_margin = delays.back();
    d.margin_is_lower_bound = true;
    return d;
  }
  d.first_failure_above = *lo + 1;
  double a = delays[*lo], b = delays[*lo + 1];
  while (b - a > o.margin_resolution) {
    const double mid = 0.5 * (a + b);
    const Map m = map_at(mid);
    d.bisection_simulations += m.simulations;
    (m.all_settle_within(o.region_radius) ? a : b) = mid;
  }
  d.regional_delay_margin = a;
  return d;
}

namespace {

void require_gain_map(const scenario::Setup& setup, const RegionOptions& o) {
  const control::ControllerKind kind = setup.controller.kind;
  require(control::has_feedback(kind),
          "Invalid basin: basin.gain_points = {} asks for a gain map, which needs a feedback controller; "
          "controller.type = {}.",
          o.gain_points, mskstab::to_string(kind));
  require(o.gain_axes == GainAxes::KpKv || control::has_feedforward(kind),
          "Invalid basin: basin.gain_axes = kp-gamma needs a feedforward; controller.type = {}.", mskstab::to_string(kind));
}

}  // namespace

GainMap gain_map(const scenario::Setup& setup, const RegionOptions& o, const stability::RootOptions& roots,
                 const sweep::SweepOptions& sweep) {
  setup.validate();
  o.validate();
  roots.validate();
  require_gain_map(setup, o);
  const control::ControllerKind kind = setup.controller.kind;
  GainMap g;
  g.axes = o.gain_axes;
  g.delay = setup.controller.delay;
  g.grid_spacing = o.gain_grid_spacing;
  g.kps = stability::linspace(o.kp_min, o.kp_max, std::max(o.gain_points, 2));
  g.seconds = o.gain_axes == GainAxes::KpKv ? stability::linspace(o.kv_min, o.kv_max, std::max(o.gain_points, 2))
                                            : stability::linspace(o.gamma_min, o.gamma_max, std::max(o.gain_points, 2));
  RegionOptions each = o;
  each.over = Over::Starts;
  each.grid_spacing = each.min_spacing = o.gain_grid_spacing;
  const model::ArmModel model = scenario::build_model(setup);
  const Vec2 theta_d = model::inverse_kinematics(model.arm, setup.task.x_d, setup.task.branch, "scenario.x_d");
  for (double second : g.seconds)
    for (double kp : g.kps) {
      scenario::Setup s = setup;
      control::Gains& gains = s.gains(kind);
      gains.kp = Vec2::Constant(kp);
      if (o.gain_axes == GainAxes::KpKv)
        gains.kv = Vec2::Constant(second);
      else {
        gains.gamma = second;
        gains.k_e.reset();
      }
      GainCell c;
      c.kp = kp;
      c.second = second;
      const auto lk = stability::lk_conditions_worst_case(model, theta_d, 0, {gains.kp, gains.kv}, g.delay);
      c.lk_target = g.delay > 0 && lk.c26 > 0 && lk.c27 > 0;
      std::optional<simulation::Scenario> sc;
      try {
        sc = scenario::build_scenario(s, model);
      } catch (const InputError&) {  // v_d <= 0 at the target with this gamma: no controller (12)-(13)
        c.controller_exists = false;
        g.cells.push_back(c);
        continue;
      }
      const stability::Roots r = stability::characteristic_roots(stability::linearize(model, sc->controller), roots);
      c.linear = r.verdict;
      c.spectral_abscissa = r.complete ? r.spectral_abscissa : std::nan("");
      const Map m = convergence_map(s, each, sweep);
      c.counts = m.counts;
      c.all_settled_radius = m.all_settled_radius;
      c.simulations = m.simulations;
      g.simulations += m.simulations;
      g.cells.push_back(c);
    }
  return g;
}

GainTally tally(const GainMap& map) {
  GainTally t;
  for (const GainCell& c : map.cells) {
    const bool all = c.controller_exists && c.counts.total() > 0 && c.counts.settled == c.counts.total();
    const bool stable = c.linear == stability::Verdict::Stable;
    t.with_controller += c.controller_exists;
    t.all_settle += all;
    t.linear_stable += stable;
    t.lk_target += c.lk_target;
    t.all_settle_where_lk_fails += all && !c.lk_target;
    t.stable_where_some_fail += stable && !all;
  }
  return t;
}

BasinAnalysis basin_analysis(const scenario::Setup& setup, const RegionOptions& o, const stability::RootOptions& roots,
                             const sweep::SweepOptions& sweep) {
  const auto t0 = std::chrono::steady_clock::now();
  setup.validate();
  o.validate();
  if (o.gain_points > 0) require_gain_map(setup, o);  // before the delay sweep's work
  BasinAnalysis a;
  a.kind = setup.controller.kind;
  a.gains = setup.controller.feedback_gains();
  a.gamma = a.kind == control::ControllerKind::Fb ? 0.0 : setup.controller.gains().gamma;
  a.x0 = setup.task.x0;
  a.x_d = setup.task.x_d;
  a.t_final = o.t_final;
  a.settle_eps = setup.solver.settle_eps;
  a.options = o;
  sweep::SweepOptions s = sweep.label.empty() ? sweep::labelled(sweep, "basin") : sweep;
  a.sweep = delay_sweep(setup, o, s);
  a.simulations = a.sweep.bisection_simulations;
  for (const Map& m : a.sweep.maps) a.simulations += m.simulations;
  if (const Map* ending = a.sweep.ending_map()) {
    a.causes = failure_causes(*ending, setup, o, s);
    a.simulations += a.causes->runs - a.causes->diverged;
  }
  if (o.gain_points > 0) {
    a.gains_map = gain_map(setup, o, roots, sweep::labelled(s, s.label + " gains"));
    a.simulations += a.gains_map->simulations;
  }
  a.wall_time = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return a;
}

const Map* DelaySweep::ending_map() const {
  if (first_failure_above) return &maps[*first_failure_above];
  for (const Map& m : maps)
    if (!m.all_settle_within(region_radius)) return &m;
  return nullptr;
}

FailureCauses failure_causes(const Map& map, const scenario::Setup& setup, const RegionOptions& o,
                             const sweep::SweepOptions& sweep) {
  const double eps = setup.solver.settle_eps;
  FailureCauses f;
  f.delay = map.delay;
  f.longer_t_final = kLongerHorizon * o.t_final;
  std::vector<Vec2> again;  // the runs that neither settled nor diverged
  for (const Cell& c : map.cells) {
    if (!c.simulated || c.status == Status::Settled) continue;
    ++f.runs;
    f.clamp_active += c.clamp_active_fraction > 0;
    if (c.status == Status::Diverged) {
      ++f.diverged;
      continue;
    }
    again.push_back(c.x);
    if (c.final_error > 10 * eps && c.max_error_last_half_second - c.final_error < eps)
      ++f.at_rest_elsewhere;
    else
      ++f.still_moving;
  }
  RegionOptions longer = o;
  longer.t_final = f.longer_t_final;
  const scenario::Setup at_delay = scenario::Setup(setup).set_delay(map.delay);
  const std::vector<unsigned char> settled = simulate_all<unsigned char>(
      again.size(), [&](std::size_t i) { return cell_scenario(at_delay, longer, again[i]); },
      [](std::size_t, const simulation::Outcome& out) { return out.status == Status::Settled; }, sweep);
  for (unsigned char s : settled) f.settle_later += s;
  return f;
}

double refinement_saving(const Map& map) {
  return map.cells.empty() ? 0.0 : 1.0 - double(map.simulations) / double(map.cells.size());
}

}  // namespace mskstab::region
