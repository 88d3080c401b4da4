#include "mskstab/basin/convergence.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <functional>
#include <limits>
#include <memory>
#include <numbers>
#include <random>
#include <span>

#include <fmt/format.h>

#include "mskstab/error.hpp"
#include "mskstab/simulation/batch_simulator.hpp"
#include "mskstab/stability/linearization.hpp"
#include "mskstab/stability/lk_conditions.hpp"
#include "mskstab/stability/maps.hpp"

namespace mskstab::basin {

using simulation::Status;

void BasinOptions::validate() const {
  validate_fields(*this);
  const std::string grid = sibling("grid_spacing"), min = sibling("min_spacing");
  require_field(min_spacing <= grid_spacing, "min_spacing", " = {} m; it must not exceed {} = {} m.", min_spacing, grid,
                grid_spacing);
  const double ratio = grid_spacing / min_spacing, k = std::round(std::log2(ratio));
  require_field(k <= 10 && std::abs(ratio - std::exp2(k)) <= 1e-9 * ratio, "min_spacing",
                " = {} m; {} / {} = {} / {} = {} must be a power of 2 (1, 2, 4, ..., 1024).", min_spacing, grid, min,
                grid_spacing, min_spacing, ratio);
  require_field(max_horizon >= t_final, "max_horizon", " = {} s; it must not be less than {} = {} s.", max_horizon,
                sibling("t_final"), t_final);
}

int BasinOptions::levels() const { return static_cast<int>(std::round(std::log2(grid_spacing / min_spacing))); }

std::vector<double> BasinOptions::delays(double configured) const {
  if (delay_points == 0) return {configured};
  if (delay_points == 1) return {delay_range.min};
  return stability::linspace(delay_range.min, delay_range.max, delay_points);
}

int BasinOptions::kept_maps() const {
  if (delay_points <= 1) return 1;
  const double gap = (delay_range.max - delay_range.min) / (delay_points - 1);  // the bisection halves one gap
  return delay_points + std::max(0, static_cast<int>(std::ceil(std::log2(gap / margin_resolution))));
}

std::vector<double> BasinOptions::horizons() const {
  std::vector<double> h{t_final};
  while (h.back() < max_horizon) h.push_back(std::min(2 * h.back(), max_horizon));
  return h;
}

void ConvergenceCounts::add(const Cell& c) {
  switch (c.convergence) {
    case Convergence::Converged:
      ++converged;
      break;
    case Convergence::Slow:
      ++slow;
      break;
    case Convergence::NotConverged:
      ++not_converged;
      break;
  }
  switch (c.why) {
    case NotConverged::None:
      break;
    case NotConverged::StillMoving:
      ++still_moving;
      break;
    case NotConverged::AtRestElsewhere:
      ++at_rest_elsewhere;
      break;
    case NotConverged::InBand:
      ++in_band;
      break;
    case NotConverged::Diverged:
      ++diverged;
      break;
  }
}

namespace {

// The setup a cell's run uses: the map's dopri5 tolerance, and an RK4 step that fits the delay
// (unused by dopri5, but checked against the delay).
scenario::Setup map_setup(const scenario::Setup& setup, const BasinOptions& o) {
  scenario::Setup s = setup;
  s.solver.method = simulation::Method::Dopri5;
  s.solver.abs_tol = s.solver.rel_tol = o.tolerance;
  s.scenario.t_final = o.t_final;
  if (s.controller.delay > 0) s.solver.step = std::min(s.solver.step, s.controller.delay);
  return s;
}

// A run of a map: a node's start (over starts, at rest in `theta`) or target (over targets), to
// `horizon`.
struct CellRun {
  Vec2 x = Vec2::Zero();
  model::JointVector<double> theta;
  double horizon = 0;
};

// What a map needs of its arm: the paper's (its model, runs in the SIMD lanes of BatchSimulator) or
// any other (model/planar_arm.hpp, runs by ChainSimulator). Every run is bitwise the run alone.
class MapArm {
 public:
  virtual ~MapArm() = default;
  // The radius of the disc the end point reaches [m].
  virtual double reach() const = 0;
  // The grid of `spacing` in the workspace, outside the singular band, with each node's posture.
  virtual std::vector<stability::ChainWorkspacePoint> workspace(double spacing, double band) const = 0;
  // Whether the controller (12)-(13) exists at target x_d (v_d > 0, W of full rank there).
  virtual bool controller_exists(const Vec2& x_d) const = 0;
  // The local decay at the configured target, or at x_d (over targets).
  virtual LocalDecay local_decay(const std::optional<Vec2>& x_d) const = 0;
  // Whether (26)-(27) are derived on the arm (in task space, J invertible: two joints).
  virtual bool lk_derived() const = 0;
  // (26) and (27) at a posture with B1 = I (where derived).
  virtual bool lk(const model::JointVector<double>& theta, const stability::LkGains& g, double T) const = 0;
  // outcomes[i] of runs[i], on the simulators of `worker` (in [0, workers)).
  virtual void run(unsigned worker, std::span<const CellRun> runs, std::span<simulation::Outcome> outcomes,
                   const StopToken& stop) = 0;
  virtual void set_workers(unsigned workers) = 0;
};

// result(i, outcome of run(i)) for i in [0, n), on the sweep: kRunsPerTask runs to a task, on the
// arm's simulators of the task's thread. Every run is bitwise the run alone, so the results depend
// neither on the threads nor on which runs share a batch.
constexpr std::size_t kRunsPerTask = 64;
template <class R, class MakeRun, class Result>
std::vector<R> simulate_all(MapArm& arm, std::size_t n, MakeRun&& make_run, Result&& result,
                            const sweep::SweepOptions& sweep) {
  struct Task {
    R r[kRunsPerTask];
  };
  arm.set_workers(sweep::thread_count(sweep));
  const std::vector<Task> tasks = sweep::map<Task>((n + kRunsPerTask - 1) / kRunsPerTask,
                                                   [&](std::size_t q, unsigned w) {
                                                     const std::size_t b = q * kRunsPerTask,
                                                                       e = std::min(n, b + kRunsPerTask);
                                                     std::vector<CellRun> runs;
                                                     runs.reserve(e - b);
                                                     for (std::size_t i = b; i < e; ++i) runs.push_back(make_run(i));
                                                     std::vector<simulation::Outcome> outcomes(runs.size());
                                                     arm.run(w, runs, outcomes, sweep.context.stop);
                                                     Task t{};
                                                     for (std::size_t i = b; i < e; ++i)
                                                       t.r[i - b] = result(i, outcomes[i - b]);
                                                     return t;
                                                   },
                                                   sweep);
  std::vector<R> out(n);
  for (std::size_t i = 0; i < n; ++i) out[i] = tasks[i / kRunsPerTask].r[i % kRunsPerTask];
  return out;
}

// What one run of a start (to one horizon) keeps: its verdict's inputs and the refinement's.
struct RunRecord {
  RunFacts facts;
  Vec2 entry = Vec2::Zero();
  bool clamp_active = false;
};

RunRecord record_of(const simulation::Outcome& out) {
  return {{out.status, out.settling_time, out.final_error, out.path_last_half_second},
          out.settling_offset,
          out.clamp_active_fraction > 0};
}

}  // namespace

std::optional<Verdict> verdict(const RunFacts& r, double horizon, bool last, bool local, double delay, double t_final,
                               double eps) {
  const auto no = [](NotConverged why) { return Verdict{Convergence::NotConverged, Evidence::None, why}; };
  if (r.status == Status::Diverged) return no(NotConverged::Diverged);
  if (r.settling_time) {
    const Convergence c = *r.settling_time <= t_final ? Convergence::Converged : Convergence::Slow;
    if (local && horizon - *r.settling_time >= delay) return Verdict{c, Evidence::LocalDecay, NotConverged::None};
    if (r.final_error <= kDeepFraction * eps) return Verdict{c, Evidence::DeepInBand, NotConverged::None};
    if (last) return no(NotConverged::InBand);
    return std::nullopt;
  }
  if (!last) return std::nullopt;
  return no(r.path_last_half_second <= kRestFraction * r.final_error ? NotConverged::AtRestElsewhere
                                                                     : NotConverged::StillMoving);
}

namespace {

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

// What the certified roots of the linearisation at the target say (any arm): LocalDecay holds where
// no clamp acts there and they are stable.
LocalDecay linear_decay(bool clamp_at_target, const stability::Roots& r) {
  LocalDecay l;
  l.clamp_at_target = clamp_at_target;
  l.linear = r.verdict;
  l.spectral_abscissa = r.complete ? r.spectral_abscissa : std::nan("");
  l.small_gain_product = std::nan("");
  l.available = !clamp_at_target && r.verdict == stability::Verdict::Stable;
  return l;
}

// Whether the local decay at the controller's target carries a start in the band to it (LocalDecay).
LocalDecay local_decay(const model::ArmModel& model, const control::Controller& c,
                       const stability::RootOptions& roots) {
  LocalDecay l = linear_decay(control::clamp_active_at_target(c),
                              stability::characteristic_roots(stability::linearize(model, c), roots));
  if (!l.clamp_at_target || !c.feedback()) return l;
  const stability::ClampedTarget ct = stability::clamped_target_at_delay(model, c, roots);
  l.mean_gain = ct.clamp_acts ? ct.roots.verdict : stability::Verdict::Undecided;
  l.small_gain_product = ct.sector_gain * ct.hinf_norm;
  l.available = ct.small_gain;
  return l;
}

// Where the clamp acts at a chain's target, the clamped arm's mean-gain linearisation and small-gain
// test (stability/clamped_target.hpp) are not derived for n joints: the evidence LocalDecay is not
// available there, and a start in the band converges on the evidence DeepInBand only.
LocalDecay local_decay(const model::PlanarArm& arm, const control::ChainController& c,
                       const stability::RootOptions& roots) {
  return linear_decay(control::clamp_active_at_target(c), stability::arm_roots(stability::linearize(arm, c), roots));
}

// The paper's arm: its closed forms, the runs in the SIMD lanes of one BatchSimulator per thread.
class PaperMapArm final : public MapArm {
 public:
  PaperMapArm(const scenario::Setup& setup, Over over, const stability::RootOptions& roots)
      : setup_(setup),
        over_(over),
        roots_(roots),
        model_(scenario::build_model(setup)),
        base_(scenario::build_scenario(setup, model_)) {}
  double reach() const override { return setup_.arm.L1 + setup_.arm.L2; }
  std::vector<stability::ChainWorkspacePoint> workspace(double h, double band) const override {
    return stability::to_chain_points(stability::workspace_grid(setup_.arm, h, band, setup_.scenario.branch));
  }
  bool controller_exists(const Vec2& x_d) const override {
    try {
      control::make_controller(model_, setup_.controller, x_d, setup_.scenario.branch);
      return true;
    } catch (const InputError&) { return false; }
  }
  LocalDecay local_decay(const std::optional<Vec2>& x_d) const override {
    return basin::local_decay(model_, x_d ? scenario_at(*x_d).controller : base_.controller, roots_);
  }
  bool lk_derived() const override { return true; }
  bool lk(const model::JointVector<double>& theta, const stability::LkGains& g, double T) const override {
    const auto r = stability::lk_conditions_worst_case(model_, Vec2(theta[0], theta[1]), 0, g, T);
    return r.c26 > 0 && r.c27 > 0;
  }
  void set_workers(unsigned n) override {
    if (sims_.size() < n) sims_.resize(n);
  }
  void run(unsigned w, std::span<const CellRun> runs, std::span<simulation::Outcome> outcomes,
           const StopToken& stop) override {
    std::vector<simulation::Scenario> scenarios;
    scenarios.reserve(runs.size());
    for (const CellRun& r : runs) {
      if (over_ == Over::Targets) {
        scenarios.push_back(scenario_at(r.x));
      } else {
        scenarios.push_back(base_);
        scenarios.back().x0 = r.x;
        scenarios.back().theta0 = Vec2(r.theta[0], r.theta[1]);
      }
      scenarios.back().t_final = r.horizon;
    }
    sims_[w].run(scenarios, outcomes, stop);
  }

 private:
  simulation::Scenario scenario_at(const Vec2& x_d) const {
    return scenario::build_scenario(scenario::Setup(setup_).set_target(x_d), model_);
  }
  scenario::Setup setup_;
  Over over_;
  stability::RootOptions roots_;
  model::ArmModel model_;
  simulation::Scenario base_;
  std::vector<simulation::BatchSimulator> sims_;
};

// Any other arm (scenario::uses_planar_arm): its nodes' postures by the posture rule, one
// ChainSimulator per thread.
class ChainMapArm final : public MapArm {
 public:
  ChainMapArm(const scenario::Setup& setup, Over over, const stability::RootOptions& roots)
      : setup_(setup), over_(over), roots_(roots), base_(scenario::build_chain_scenario(setup)) {
    require(base_.arm.joints() >= 2,
            "Invalid arm: {} has one joint; a convergence map is drawn over the plane the end point reaches, which "
            "takes at least two.",
            scenario::arm_key(setup));
  }
  double reach() const override { return stability::chain_reach(base_.arm).max; }
  std::vector<stability::ChainWorkspacePoint> workspace(double h, double band) const override {
    return stability::workspace_grid_n(base_.arm, h, band, [&](const Vec2& x) {
      return scenario::planar_posture(setup_, base_.arm, x, "basin.min_spacing");
    });
  }
  bool controller_exists(const Vec2& x_d) const override {
    try {
      scenario_at(x_d);
      return true;
    } catch (const InputError&) { return false; }
  }
  LocalDecay local_decay(const std::optional<Vec2>& x_d) const override {
    return basin::local_decay(base_.arm, x_d ? scenario_at(*x_d).controller : base_.controller, roots_);
  }
  bool lk_derived() const override { return base_.arm.joints() == 2; }
  bool lk(const model::JointVector<double>& theta, const stability::LkGains& g, double T) const override {
    MSKSTAB_DEMAND(lk_derived());
    const auto r = stability::lk_conditions_worst_case(base_.arm, Vec2(theta[0], theta[1]), 0, g, T);
    return r.c26 > 0 && r.c27 > 0;
  }
  void set_workers(unsigned n) override {
    if (sims_.size() < n) {
      sims_.resize(n);
      starts_.resize(n, base_);
    }
  }
  void run(unsigned w, std::span<const CellRun> runs, std::span<simulation::Outcome> outcomes,
           const StopToken& stop) override {
    for (std::size_t i = 0; i < runs.size(); ++i) {
      const CellRun& r = runs[i];
      if (over_ == Over::Targets) {
        simulation::ChainScenario sc = scenario_at(r.x);
        sc.t_final = r.horizon;
        outcomes[i] = sims_[w].run(sc, stop);
      } else {  // the worker's own copy of the scenario: no arm copied per run
        simulation::ChainScenario& sc = starts_[w];
        sc.x0 = r.x;
        sc.theta0 = r.theta;
        sc.t_final = r.horizon;
        outcomes[i] = sims_[w].run(sc, stop);
      }
    }
  }

 private:
  simulation::ChainScenario scenario_at(const Vec2& x_d) const {
    return scenario::build_chain_scenario(scenario::Setup(setup_).set_target(x_d), base_.arm);
  }
  scenario::Setup setup_;
  Over over_;
  stability::RootOptions roots_;
  simulation::ChainScenario base_;
  std::vector<simulation::ChainSimulator> sims_;
  std::vector<simulation::ChainScenario> starts_;
};

std::unique_ptr<MapArm> map_arm(const scenario::Setup& setup, Over over, const stability::RootOptions& roots) {
  if (scenario::uses_planar_arm(setup)) return std::make_unique<ChainMapArm>(setup, over, roots);
  return std::make_unique<PaperMapArm>(setup, over, roots);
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

// A square of the lattice: corners (a, b) and (a + s, b + s).
struct Block {
  int a, b, s;
};

class MapBuilder {
 public:
  MapBuilder(const scenario::Setup& setup, const BasinOptions& o, const stability::RootOptions& roots,
             const sweep::SweepOptions& sweep)
      : setup_(map_setup(setup, o)),
        o_(o),
        roots_(stability::stopping(roots, sweep.context.stop)),
        sweep_(sweep),
        arm_(map_arm(setup_, o.over, roots_)),
        horizons_(o.horizons()) {
    stability::require_grid(arm_->reach(), o.min_spacing, "min_spacing");
    lattice_ = {o.min_spacing, static_cast<int>(std::floor(arm_->reach() / o.min_spacing))};
    const std::size_t size = std::size_t(lattice_.side()) * std::size_t(lattice_.side());
    node_.assign(size, Node::Outside);
    joints_ = 0;
    cells_.assign(size, Cell{});
    owner_.assign(size, -1);
    settled_at_t_final_.assign(size, std::nullopt);
    clamp_active_.assign(size, 0);
    // The nodes in the workspace: the lk-map grid of the finest spacing.
    for (const stability::ChainWorkspacePoint& p : arm_->workspace(o.min_spacing, o.singular_band)) {
      if (o.over == Over::Targets && !arm_->controller_exists(p.x)) {
        ++excluded_;
        continue;
      }
      const std::size_t k = lattice_.index(static_cast<int>(std::lround(p.x[0] / o.min_spacing)),
                                           static_cast<int>(std::lround(p.x[1] / o.min_spacing)));
      node_[k] = Node::Unknown;
      if (joints_ == 0) {
        joints_ = int(p.theta.size());
        theta_.assign(size * std::size_t(joints_), 0.0);
      }
      std::copy(p.theta.begin(), p.theta.end(), theta_.begin() + std::ptrdiff_t(k * std::size_t(joints_)));
    }
    if (o.over == Over::Starts) local_ = arm_->local_decay(std::nullopt);
  }

  Map build() {
    const int S = 1 << o_.levels();
    const int m = (lattice_.n + S - 1) / S;  // coarse cells cover [-m S, m S]^2
    std::vector<std::size_t> first;
    for (int j = -m * S; j <= m * S; j += S)
      for (int i = -m * S; i <= m * S; i += S)
        if (valid(i, j)) first.push_back(lattice_.index(i, j));
    require_field(!first.empty(), "grid_spacing",
                  " = {} m gives no grid point in the workspace outside the singular band {} = {}; make it smaller.",
                  o_.grid_spacing, sibling("singular_band"), o_.singular_band);
    // The fixed end is an equilibrium (over starts) or the start itself (over targets): a node there
    // answers unlike its neighbours where the target is unstable, and is always simulated.
    const Vec2 end = (o_.over == Over::Starts ? setup_.scenario.x_d : setup_.scenario.x0) / o_.min_spacing;
    const Vec2 node = end.array().round();
    if ((end - node).norm() < 1e-9 && valid(int(node[0]), int(node[1])))
      first.push_back(lattice_.index(int(node[0]), int(node[1])));
    simulate(first, fmt::format("{:g} mm grid", 1e3 * o_.grid_spacing));
    std::vector<Block> blocks;
    for (int b = -m * S; b < m * S; b += S)
      for (int a = -m * S; a < m * S; a += S) blocks.push_back({a, b, S});
    refine(std::move(blocks));
    infer();
    check();
    return collect();
  }

 private:
  bool valid(int i, int j) const { return lattice_.inside(i, j) && node_[lattice_.index(i, j)] != Node::Outside; }
  static bool settled(const Cell& c) { return c.status == Status::Settled; }
  Cell& cell(int i, int j) { return cells_[lattice_.index(i, j)]; }

  // Status is "final error <= settle_eps" (or divergence): a corner whose final error at t_final is
  // within a factor kMarginal of the band may have neighbours of the other status inside the cell.
  static constexpr double kMarginal = 4;
  bool marginal(const Cell& c) const {
    const double eps = setup_.scenario.settle_eps;
    return c.status != Status::Diverged && c.final_error > eps / kMarginal && c.final_error < eps * kMarginal;
  }
  // A corner settling within late_fraction t_final of t_final (at t_final, or in the verdict's run)
  // may have neighbours on the other side of t_final.
  bool late(std::size_t k) const {
    const double tf = o_.t_final, w = o_.late_fraction * tf;
    const auto near = [&](const std::optional<double>& t) { return t && std::abs(*t - tf) < w; };
    return near(cells_[k].settling_time) || near(settled_at_t_final_[k]);
  }
  // A cell whose nodes are all in the workspace and whose corners agree: same verdict and status,
  // none near the band or settling near t_final, and converging corners entering the band from
  // directions at most entry_angle apart.
  bool uniform(const Block& c) const {
    for (int j = c.b; j <= c.b + c.s; ++j)
      for (int i = c.a; i <= c.a + c.s; ++i)
        if (!valid(i, j)) return false;
    const std::array<std::size_t, 4> k{lattice_.index(c.a, c.b), lattice_.index(c.a + c.s, c.b),
                                       lattice_.index(c.a, c.b + c.s), lattice_.index(c.a + c.s, c.b + c.s)};
    const Cell& c0 = cells_[k[0]];
    const double cos_max = std::cos(o_.entry_angle * std::numbers::pi / 180);
    for (std::size_t q = 0; q < 4; ++q) {
      const Cell& cq = cells_[k[q]];
      if (cq.convergence != c0.convergence) return false;
      if (!converges(cq.convergence)) continue;  // nothing else is inferred there
      if (settled(cq) != settled(c0) || marginal(cq) || late(k[q])) return false;
      for (std::size_t r = 0; r < q; ++r) {
        const Vec2 &u = cq.entry, &v = cells_[k[r]].entry;
        const double nu = u.norm(), nv = v.norm();
        if (nu > 0 && nv > 0 && u.dot(v) < cos_max * nu * nv) return false;
      }
    }
    return true;
  }

  // Halves the blocks that are not uniform, level by level, simulating their new nodes, down to
  // min_spacing; the uniform ones are recorded (their other nodes are inferred by infer()).
  void refine(std::vector<Block> blocks) {
    while (!blocks.empty()) {
      const int s = blocks.front().s;
      std::vector<Block> next;
      std::vector<std::size_t> batch;
      for (const Block& c : blocks) {
        MSKSTAB_DEMAND(c.s == s);
        bool any = false;
        for (int j = c.b; j <= c.b + s && !any; ++j)
          for (int i = c.a; i <= c.a + s && !any; ++i) any = valid(i, j);
        if (!any) continue;
        if (uniform(c)) {
          uniform_.push_back(c);
          continue;
        }
        if (s == 1) continue;  // every node of the cell is a corner
        const int h = s / 2;
        for (const auto& [i, j] : {std::array<int, 2>{c.a + h, c.b},
                                   {c.a, c.b + h},
                                   {c.a + h, c.b + h},
                                   {c.a + s, c.b + h},
                                   {c.a + h, c.b + s}})
          if (valid(i, j) && node_[lattice_.index(i, j)] != Node::Simulated) batch.push_back(lattice_.index(i, j));
        for (const auto& [i, j] : {std::array<int, 2>{c.a, c.b}, {c.a + h, c.b}, {c.a, c.b + h}, {c.a + h, c.b + h}})
          next.push_back({i, j, h});
      }
      simulate(batch, fmt::format("refinement to {:g} mm", 1e3 * o_.min_spacing * s / 2));
      blocks = std::move(next);
    }
  }

  // The nodes of every uniform block that are not simulated take the block's corners' answers.
  void infer() {
    for (std::size_t k = 0; k < node_.size(); ++k)
      if (node_[k] == Node::Inferred) node_[k] = Node::Unknown;
    for (std::size_t u = 0; u < uniform_.size(); ++u) {
      const Block& c = uniform_[u];
      if (c.s == 0) continue;  // withdrawn by the check
      const Cell& corner = cells_[lattice_.index(c.a, c.b)];
      for (int j = c.b; j <= c.b + c.s; ++j)
        for (int i = c.a; i <= c.a + c.s; ++i) {
          const std::size_t k = lattice_.index(i, j);
          if (node_[k] != Node::Unknown) continue;
          node_[k] = Node::Inferred;
          owner_[k] = static_cast<int>(u);
          Cell& n = cells_[k];
          n = Cell{};
          n.x = lattice_.x(i, j);
          n.convergence = corner.convergence;
          n.status = settled(corner) ? Status::Settled : Status::NotSettled;
          n.status_known = converges(corner.convergence);
        }
    }
  }

  // Rounds of check_samples inferred nodes (seeded), simulated; a node whose inferred answers were
  // wrong withdraws the uniform blocks within its block's size of it, which are refined again.
  // Stops at the first round without a disagreement (or when nothing is inferred).
  void check() {
    if (o_.check_samples == 0) return;
    std::mt19937_64 rng(static_cast<std::uint64_t>(o_.check_seed));
    for (;;) {
      std::vector<std::size_t> inferred;
      for (std::size_t k = 0; k < node_.size(); ++k)
        if (node_[k] == Node::Inferred) inferred.push_back(k);
      if (inferred.empty()) return;
      // A partial Fisher-Yates shuffle with the generator's raw output (the same sample on every
      // platform and process).
      const std::size_t n = std::min<std::size_t>(inferred.size(), std::size_t(o_.check_samples));
      for (std::size_t q = 0; q < n; ++q) std::swap(inferred[q], inferred[q + rng() % (inferred.size() - q)]);
      inferred.resize(n);
      std::vector<std::pair<std::size_t, Cell>> guessed;
      for (std::size_t k : inferred) guessed.emplace_back(k, cells_[k]);
      ++check_.rounds;
      check_.samples += n;
      check_.last_samples = n;
      simulate(inferred, fmt::format("inference check, round {}", check_.rounds));
      std::vector<unsigned char> withdrawn(uniform_.size(), 0);
      for (const auto& [k, g] : guessed) {
        cells_[k].checked = true;
        if (cells_[k].convergence == g.convergence && (!g.status_known || settled(cells_[k]) == settled(g))) continue;
        ++check_.disagreements;
        const int r = uniform_[std::size_t(owner_[k])].s;
        const int i0 = int(k % std::size_t(lattice_.side())) - lattice_.n,
                  j0 = int(k / std::size_t(lattice_.side())) - lattice_.n;
        for (std::size_t u = 0; u < uniform_.size(); ++u) {
          const Block& c = uniform_[u];
          if (c.s > 0 && c.a <= i0 + r && c.a + c.s >= i0 - r && c.b <= j0 + r && c.b + c.s >= j0 - r) withdrawn[u] = 1;
        }
      }
      std::vector<Block> again;
      for (std::size_t u = 0; u < uniform_.size(); ++u)
        if (withdrawn[u]) {
          again.push_back(uniform_[u]);
          uniform_[u].s = 0;
        }
      if (again.empty()) return;
      // Withdrawn blocks are refined again from their own size down, the largest first.
      std::sort(again.begin(), again.end(), [](const Block& p, const Block& q) { return p.s > q.s; });
      infer();  // the withdrawn blocks' nodes are unknown again
      for (std::size_t b = 0; b < again.size();) {
        std::size_t e = b;
        while (e < again.size() && again[e].s == again[b].s) ++e;
        refine_from(std::vector<Block>(again.begin() + std::ptrdiff_t(b), again.begin() + std::ptrdiff_t(e)));
        b = e;
      }
      infer();
    }
  }
  // A withdrawn block is not uniform by definition: it is split at once.
  void refine_from(std::vector<Block> blocks) {
    std::vector<Block> halves;
    std::vector<std::size_t> batch;
    const int s = blocks.front().s, h = s / 2;
    if (s == 1) return;
    for (const Block& c : blocks) {
      for (const auto& [i, j] : {std::array<int, 2>{c.a + h, c.b},
                                 {c.a, c.b + h},
                                 {c.a + h, c.b + h},
                                 {c.a + s, c.b + h},
                                 {c.a + h, c.b + s}})
        if (valid(i, j) && node_[lattice_.index(i, j)] != Node::Simulated) batch.push_back(lattice_.index(i, j));
      for (const auto& [i, j] : {std::array<int, 2>{c.a, c.b}, {c.a + h, c.b}, {c.a, c.b + h}, {c.a + h, c.b + h}})
        halves.push_back({i, j, h});
    }
    simulate(batch, fmt::format("check's refinement to {:g} mm", 1e3 * o_.min_spacing * h));
    refine(std::move(halves));
  }

  // Runs the nodes (each into its own slot: the map does not depend on the threads or on which runs
  // share a batch) to t_final, and those without a verdict again for each longer horizon.
  void simulate(std::vector<std::size_t> nodes, const std::string& what) {
    std::sort(nodes.begin(), nodes.end());
    nodes.erase(std::unique(nodes.begin(), nodes.end()), nodes.end());
    nodes.erase(std::remove_if(nodes.begin(), nodes.end(), [&](std::size_t k) { return node_[k] == Node::Simulated; }),
                nodes.end());
    if (nodes.empty()) return;
    const double T = setup_.controller.delay, eps = setup_.scenario.settle_eps;
    // Over targets, each target has its own linearisation.
    std::vector<unsigned char> local(nodes.size(), local_.available);
    if (o_.over == Over::Targets)
      local = sweep::map<unsigned char>(
          nodes.size(), [&](std::size_t q, unsigned) { return arm_->local_decay(point(nodes[q])).available; },
          label(fmt::format("{}: linearisations at {} targets", what, nodes.size())));
    struct First {
      Cell cell;
      RunRecord run;
    };
    const std::vector<First> first = simulate_all<First>(
        *arm_, nodes.size(), [&](std::size_t q) { return run_of(nodes[q], horizons_.front()); },
        [&](std::size_t q, const simulation::Outcome& out) {
          return First{to_cell(point(nodes[q]), out), record_of(out)};
        },
        label(fmt::format("{}: {} runs of {:g} s", what, nodes.size(), horizons_.front())));
    runs_ += nodes.size();
    std::vector<std::size_t> open;  // indices into nodes without a verdict yet
    for (std::size_t q = 0; q < nodes.size(); ++q) {
      const std::size_t k = nodes[q];
      cells_[k] = first[q].cell;
      node_[k] = Node::Simulated;
      settled_at_t_final_[k] = first[q].run.facts.settling_time;
      if (!decide(k, first[q].run, 0, local[q], T, eps)) open.push_back(q);
    }
    simulations_ += nodes.size();
    for (std::size_t h = 1; h < horizons_.size() && !open.empty(); ++h) {
      const std::vector<RunRecord> again = simulate_all<RunRecord>(
          *arm_, open.size(), [&](std::size_t q) { return run_of(nodes[open[q]], horizons_[h]); },
          [](std::size_t, const simulation::Outcome& out) { return record_of(out); },
          label(fmt::format("{}: {} runs again, for {:g} s", what, open.size(), horizons_[h])));
      runs_ += open.size();
      std::vector<std::size_t> still;
      for (std::size_t q = 0; q < open.size(); ++q)
        if (!decide(nodes[open[q]], again[q], h, local[open[q]], T, eps)) still.push_back(open[q]);
      open = std::move(still);
    }
    MSKSTAB_DEMAND(open.empty());
  }
  // Sets the verdict of node k from its run to horizons_[h]; false when it needs a longer run.
  bool decide(std::size_t k, const RunRecord& r, std::size_t h, bool local, double T, double eps) {
    const auto v = verdict(r.facts, horizons_[h], h + 1 == horizons_.size(), local, T, o_.t_final, eps);
    if (!v) return false;
    Cell& c = cells_[k];
    c.convergence = v->convergence;
    c.evidence = v->evidence;
    c.why = v->why;
    c.horizon = horizons_[h];
    c.settling_time = r.facts.settling_time;
    c.entry = r.entry;
    clamp_active_[k] = c.clamp_active_fraction > 0 || r.clamp_active;
    return true;
  }
  sweep::SweepOptions label(const std::string& what) const {
    sweep::SweepOptions s = sweep_;
    s.label = fmt::format("{}{}T = {:g} s, {}, counted in tasks of {} runs", s.label, s.label.empty() ? "" : " ",
                          setup_.controller.delay, what, kRunsPerTask);
    return s;
  }
  // The end point of lattice node k.
  Vec2 point(std::size_t k) const {
    const int side = lattice_.side();
    return lattice_.x(int(k % side) - lattice_.n, int(k / side) - lattice_.n);
  }

  CellRun run_of(std::size_t k, double horizon) const { return {point(k), theta(k), horizon}; }
  // The posture of workspace node k.
  model::JointVector<double> theta(std::size_t k) const {
    model::JointVector<double> t(joints_);
    for (int i = 0; i < joints_; ++i) t[i] = theta_[k * std::size_t(joints_) + std::size_t(i)];
    return t;
  }

  Map collect() const {
    Map map;
    map.over = o_.over;
    map.delay = setup_.controller.delay;
    map.fixed_end = o_.over == Over::Starts ? setup_.scenario.x_d : setup_.scenario.x0;
    map.spacing = o_.min_spacing;
    map.t_final = o_.t_final;
    map.max_horizon = o_.max_horizon;
    map.simulations = simulations_;
    map.runs = runs_;
    map.check = check_;
    map.local = local_;
    map.excluded_targets = excluded_;
    map.lk_defined =
        setup_.controller.kind != control::ControllerKind::Ff && setup_.controller.delay > 0 && arm_->lk_derived();
    std::optional<stability::LkGains> lk_gains;
    if (map.lk_defined) {
      const control::Gains& g = setup_.controller.feedback_gains();
      lk_gains = stability::LkGains{g.kp, g.kv};
    }
    std::vector<double> ts, peaks;
    const int side = lattice_.side(), S = 1 << o_.levels();  // the first grid: every S-th node
    double nearest = std::numeric_limits<double>::infinity(), nearest_unsettled = nearest;
    for (std::size_t k = 0; k < node_.size(); ++k) {
      if (node_[k] != Node::Simulated && node_[k] != Node::Inferred) continue;
      Cell c = cells_[k];
      if (lk_gains) c.lk = arm_->lk(theta(k), *lk_gains, map.delay);
      map.cells.push_back(c);
      map.counts.add(c);
      map.inferred += !c.simulated;
      if (!c.status_known)
        ++map.settled_by_t_final.unknown;
      else
        switch (c.status) {
          case Status::Settled:
            ++map.settled_by_t_final.settled;
            break;
          case Status::NotSettled:
            ++map.settled_by_t_final.not_settled;
            break;
          case Status::Diverged:
            ++map.settled_by_t_final.diverged;
            break;
        }
      const double d = (c.x - map.fixed_end).norm();
      if (!converges(c.convergence)) nearest = std::min(nearest, d);
      if (c.status != Status::Settled)
        nearest_unsettled = std::min(nearest_unsettled, d);  // unknown: not shown settled
      if (c.simulated && !converges(c.convergence) && clamp_active_[k]) ++map.clamp_active_not_converging;
      // Quantiles over the first grid's nodes: an even sample of the region, where the refined
      // nodes crowd its boundary.
      const bool coarse = (int(k % side) - lattice_.n) % S == 0 && (int(k / side) - lattice_.n) % S == 0;
      if (coarse && c.simulated && c.status == Status::Settled) {
        if (c.settling_time_1mm) ts.push_back(*c.settling_time_1mm);
        peaks.push_back(c.peak_tension);
      }
    }
    if (std::isfinite(nearest)) map.all_converge_radius = nearest;
    if (std::isfinite(nearest_unsettled)) map.all_settled_radius = nearest_unsettled;
    map.check.error_bound = map.inferred == 0             ? 0.0
                            : map.check.last_samples == 0 ? 1.0
                                                          : std::min(1.0, 3.0 / double(map.check.last_samples));
    map.settling_time_1mm = quantiles(ts);
    map.peak_tension = quantiles(peaks);
    return map;
  }

  scenario::Setup setup_;
  BasinOptions o_;
  stability::RootOptions roots_;
  sweep::SweepOptions sweep_;
  std::unique_ptr<MapArm> arm_;
  std::vector<double> horizons_;
  LocalDecay local_;
  Lattice lattice_{};
  std::vector<Node> node_;
  int joints_ = 0;
  std::vector<double> theta_;  // joints_ angles per lattice node (those of the workspace set) [rad]
  std::vector<Cell> cells_;
  std::vector<int> owner_;                                 // the uniform block an inferred node takes its answers from
  std::vector<std::optional<double>> settled_at_t_final_;  // t_s(settle_eps) of the run to t_final
  std::vector<unsigned char> clamp_active_;                // a run of the node had the clamp act
  std::vector<Block> uniform_;
  InferenceCheck check_;
  std::size_t simulations_ = 0, runs_ = 0, excluded_ = 0;
};

}  // namespace

bool Map::all_converge_within(double radius) const {
  if (radius <= 0) return all_converge();
  return !all_converge_radius || *all_converge_radius > radius;
}

namespace {

scenario::Setup cell_setup(const scenario::Setup& setup, const BasinOptions& o, const Vec2& x, double horizon) {
  scenario::Setup s = map_setup(setup, o);
  if (horizon > 0) s.scenario.t_final = horizon;
  if (o.over == Over::Starts)
    s.set_start(x);
  else
    s.set_target(x);
  return s;
}

}  // namespace

simulation::Scenario cell_scenario(const scenario::Setup& setup, const BasinOptions& o, const Vec2& x, double horizon) {
  return scenario::build_scenario(cell_setup(setup, o, x, horizon));
}

simulation::Outcome cell_outcome(const scenario::Setup& setup, const BasinOptions& o, const Vec2& x, double horizon) {
  return scenario::simulate(cell_setup(setup, o, x, horizon));
}

Map convergence_map(const scenario::Setup& setup, const BasinOptions& options, const stability::RootOptions& roots,
                    const sweep::SweepOptions& sweep) {
  options.validate();
  const auto t0 = std::chrono::steady_clock::now();
  Map m = MapBuilder(setup, options, roots, sweep).build();
  m.wall_time = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return m;
}

DelaySweep delay_sweep(const scenario::Setup& setup, const BasinOptions& o, const stability::RootOptions& roots,
                       const sweep::SweepOptions& sweep) {
  o.validate();
  DelaySweep d;
  d.region_radius = o.region_radius;
  d.margin_resolution = o.margin_resolution;
  const std::vector<double> delays = o.delays(setup.controller.delay);
  d.swept = delays.size() > 1;
  // Each map's progress names its step: "delay 3/12", "bisection 2".
  auto map_at = [&](double T, const std::string& step) {
    return convergence_map(scenario::Setup(setup).set_delay(T), o, roots,
                           d.swept ? sweep::labelled(sweep, fmt::format("{} {}", sweep.label, step)) : sweep);
  };
  using clock = std::chrono::steady_clock;
  const auto t0 = clock::now();
  for (std::size_t i = 0; i < delays.size(); ++i)
    d.maps.push_back(map_at(delays[i], fmt::format("delay {}/{}", i + 1, delays.size())));
  d.sweep_time = std::chrono::duration<double>(clock::now() - t0).count();
  if (!d.swept) return d;
  std::optional<std::size_t> lo;  // the largest delay of the sweep at which every cell converges
  for (std::size_t i = 0; i < d.maps.size(); ++i)
    if (d.maps[i].all_converge_within(o.region_radius)) lo = i;
  if (!lo) return d;
  for (std::size_t i = 0; i < *lo; ++i)
    d.non_monotone = d.non_monotone || !d.maps[i].all_converge_within(o.region_radius);
  if (*lo + 1 == d.maps.size()) {
    d.regional_delay_margin = delays.back();
    d.margin_is_lower_bound = true;
    return d;
  }
  d.first_failure_above = *lo + 1;
  double a = delays[*lo], b = delays[*lo + 1];
  const auto t1 = clock::now();
  while (b - a > o.margin_resolution) {
    const double mid = 0.5 * (a + b);
    d.bisection.push_back(map_at(mid, fmt::format("margin bisection {}", d.bisection.size() + 1)));
    const Map& m = d.bisection.back();
    d.bisection_simulations += m.simulations;
    (m.all_converge_within(o.region_radius) ? a : b) = mid;
  }
  d.bisection_time = std::chrono::duration<double>(clock::now() - t1).count();
  d.regional_delay_margin = a;
  return d;
}

namespace {

void require_gain_map(const scenario::Setup& setup, const BasinOptions& o) {
  const control::ControllerKind kind = setup.controller.kind;
  require_field(control::has_feedback(kind), "gain_points",
                " = {} asks for a gain map, which needs a feedback controller; controller.kind = {}.", o.gain_points,
                mskstab::to_string(kind));
  require_field(o.gain_axes == GainAxes::KpKv || control::has_feedforward(kind), "gain_axes",
                " = kp-gamma needs a feedforward; controller.kind = {}.", mskstab::to_string(kind));
  // The map varies the controller's constant gains, which a schedule of them must end at.
  const control::ScheduleOptions& s = setup.controller.schedule;
  const bool mapped = s.kp || (o.gain_axes == GainAxes::KpKv ? s.kv.has_value() : s.gamma.has_value());
  require_field(!s.active() || !mapped, "gain_points",
                " = {} asks for a gain map over the gains that controller.schedule schedules; the map varies constant "
                "gains: remove the schedule of the mapped gains or set basin.gain_points = 0.",
                o.gain_points);
}

}  // namespace

GainMap gain_map(const scenario::Setup& setup, const BasinOptions& o, const stability::RootOptions& roots,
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
  g.kps = stability::linspace(o.kp_range.min, o.kp_range.max, std::max(o.gain_points, 2));
  g.seconds = o.gain_axes == GainAxes::KpKv
                  ? stability::linspace(o.kv_range.min, o.kv_range.max, std::max(o.gain_points, 2))
                  : stability::linspace(o.gamma_range.min, o.gamma_range.max, std::max(o.gain_points, 2));
  BasinOptions each = o;
  each.over = Over::Starts;
  each.grid_spacing = each.min_spacing = o.gain_grid_spacing;
  // (26)-(27) at the target, where they are derived (the paper's arm, and any two-joint arm).
  std::function<bool(const stability::LkGains&)> lk_at_target;
  if (!scenario::uses_planar_arm(setup)) {
    const model::ArmModel model = scenario::build_model(setup);
    const Vec2 theta_d = scenario::target_angles(setup);
    lk_at_target = [model, theta_d, T = g.delay](const stability::LkGains& gains) {
      const auto lk = stability::lk_conditions_worst_case(model, theta_d, 0, gains, T);
      return lk.c26 > 0 && lk.c27 > 0;
    };
  } else if (const simulation::ChainScenario cs = scenario::build_chain_scenario(setup); cs.arm.joints() == 2) {
    const Vec2 theta_d(cs.controller.theta_d[0], cs.controller.theta_d[1]);
    lk_at_target = [arm = cs.arm, theta_d, T = g.delay](const stability::LkGains& gains) {
      const auto lk = stability::lk_conditions_worst_case(arm, theta_d, 0, gains, T);
      return lk.c26 > 0 && lk.c27 > 0;
    };
  }
  g.lk_defined = g.delay > 0 && lk_at_target;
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
      c.lk_target = g.lk_defined && lk_at_target({gains.kp, gains.kv});
      try {
        scenario::validate_scenario(s);
      } catch (const InputError&) {  // v_d <= 0 at the target with this gamma: no controller (12)-(13)
        c.controller_exists = false;
        g.cells.push_back(c);
        continue;
      }
      const Map m = [&] {
        try {
          const std::size_t pair = g.cells.size() + 1, pairs = g.kps.size() * g.seconds.size();
          return convergence_map(
              s, each, roots,
              sweep::labelled(sweep, fmt::format("{} pair {}/{} (kp = {:g}, {} = {:g})", sweep.label, pair, pairs, kp,
                                                 o.gain_axes == GainAxes::KpKv ? "kv" : "gamma", second)));
        } catch (const FieldError& e) {  // each map's grid is gain_grid_spacing's
          if (e.path() != "grid_spacing" && e.path() != "min_spacing") throw;
          throw FieldError("gain_grid_spacing", e.detail());
        }
      }();
      c.linear = m.local.linear;  // the map's certified linearisation at its target
      c.spectral_abscissa = m.local.spectral_abscissa;
      c.counts = m.counts;
      c.settled_by_t_final = m.settled_by_t_final;
      c.all_converge_radius = m.all_converge_radius;
      c.simulations = m.simulations;
      g.simulations += m.simulations;
      g.runs += m.runs;
      g.cells.push_back(c);
    }
  return g;
}

GainTally tally(const GainMap& map) {
  GainTally t;
  for (const GainCell& c : map.cells) {
    const bool all = c.controller_exists && c.counts.total() > 0 && c.counts.converging() == c.counts.total();
    const bool stable = c.linear == stability::Verdict::Stable;
    t.with_controller += c.controller_exists;
    t.all_converge += all;
    t.linear_stable += stable;
    t.lk_target += c.lk_target;
    t.all_converge_where_lk_fails += all && !c.lk_target;
    t.stable_where_some_fail += stable && !all;
  }
  return t;
}

BasinAnalysis basin_analysis(const scenario::Setup& setup, const BasinOptions& o, const stability::RootOptions& roots,
                             const sweep::SweepOptions& sweep) {
  using clock = std::chrono::steady_clock;
  const auto t0 = clock::now();
  setup.validate();
  o.validate();
  roots.validate();
  if (o.gain_points > 0) require_gain_map(setup, o);  // before the delay sweep's work
  BasinAnalysis a;
  if (scenario::uses_planar_arm(setup)) {
    const model::PlanarArm arm = scenario::build_planar_arm(setup);
    a.arm = arm.name;
    a.chain = true;
    a.lk_derived = arm.joints() == 2;
  }
  a.kind = setup.controller.kind;
  a.gains = setup.controller.feedback_gains();
  a.gamma = a.kind == control::ControllerKind::Fb ? 0.0 : setup.controller.gains().gamma;
  a.x0 = setup.scenario.x0;
  a.x_d = setup.scenario.x_d;
  a.delay = setup.controller.delay;
  a.t_final = o.t_final;
  a.settle_eps = setup.scenario.settle_eps;
  a.options = o;
  sweep::SweepOptions s = sweep.label.empty() ? sweep::labelled(sweep, "basin") : sweep;
  a.sweep = delay_sweep(setup, o, roots, s);
  for (const Map& m : a.sweep.maps) {
    a.simulations += m.simulations;
    a.runs += m.runs;
  }
  for (const Map& m : a.sweep.bisection) {
    a.simulations += m.simulations;
    a.runs += m.runs;
  }
  const auto t1 = clock::now();
  if (o.gain_points > 0) {
    a.gains_map = gain_map(setup, o, roots, sweep::labelled(s, s.label + " gains"));
    a.simulations += a.gains_map->simulations;
    a.runs += a.gains_map->runs;
  }
  const auto t2 = clock::now();
  a.wall_time = std::chrono::duration<double>(t2 - t0).count();
  a.gain_map_time = std::chrono::duration<double>(t2 - t1).count();
  a.sweep_time = a.sweep.sweep_time;
  a.bisection_time = a.sweep.bisection_time;
  return a;
}

const Map* DelaySweep::ending_map() const {
  if (first_failure_above) return &maps[*first_failure_above];
  for (const Map& m : maps)
    if (!m.all_converge_within(region_radius)) return &m;
  return nullptr;
}

double refinement_saving(const Map& map) {
  return map.cells.empty() ? 0.0 : 1.0 - double(map.simulations) / double(map.cells.size());
}

}  // namespace mskstab::basin
