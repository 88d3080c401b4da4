#include "mskstab/stability/maps.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdlib>
#include <functional>
#include <limits>
#include <optional>

#include <Eigen/LU>

#include "mskstab/error.hpp"

namespace mskstab::stability {

void AnalysisOptions::validate() const {
  validate_fields(*this);
  within("roots", [&] { roots.validate(); });
  within("potential", [&] { potential.validate(); });
}

double grid_cells(double reach, double h) {
  const double n = 2 * std::floor(reach / h) + 1;
  return n * n;
}
double grid_cells(const model::ArmParameters& arm, double h) { return grid_cells(arm.L1 + arm.L2, h); }

double grid_memory_limit() {
  if (const char* v = std::getenv("MSKSTAB_MAX_MEMORY_GB")) {
    char* end = nullptr;
    const double gb = std::strtod(v, &end);
    require(end != v && *end == 0 && std::isfinite(gb) && gb > 0,
            "Invalid environment: MSKSTAB_MAX_MEMORY_GB = \"{}\"; it must be a number of GB > 0.", printable(v));
    return gb * 1e9;
  }
  return kDefaultMaxMemoryGb * 1e9;
}

void require_grid(const model::ArmParameters& arm, double spacing, std::string_view key, double bytes_per_cell) {
  require_grid(arm.L1 + arm.L2, spacing, key, bytes_per_cell);
}

void require_grid(double reach, double spacing, std::string_view key, double bytes_per_cell) {
  const double cells = grid_cells(reach, spacing);
  require_field(cells <= kMaxGridCells, key, " = {} m makes a grid of {:.3g} cells; at most {:g}: raise it.", spacing,
                cells, kMaxGridCells);
  const double bytes = cells * bytes_per_cell, limit = grid_memory_limit();
  require_field(bytes <= limit, key,
                " = {} m makes a grid of {:.3g} cells whose tables need about {:.3g} GB; at most {:.3g} GB "
                "(MSKSTAB_MAX_MEMORY_GB): raise it.",
                spacing, cells, bytes / 1e9, limit / 1e9);
}

namespace {

// The points x = (i h, j h) with rmin < |x| < rmax, each with the posture `pose` gives it (none:
// the point is left out).
template <class Point, class Pose>
std::vector<Point> annulus_grid(double rmin, double rmax, double h, Pose&& pose) {
  std::vector<Point> out;
  const int n = static_cast<int>(std::floor(rmax / h));
  for (int j = -n; j <= n; ++j)
    for (int i = -n; i <= n; ++i) {
      const Vec2 x(i * h, j * h);
      const double r = x.norm();
      if (!(r > rmin && r < rmax)) continue;
      if (auto th = pose(x)) out.push_back({x, *th});
    }
  return out;
}

// The links' lengths of the chain, the last one's to the end point.
std::vector<double> reach_lengths(const model::PlanarArm& arm) {
  const int n = arm.joints();
  const model::BodyPoint e = arm.chain.effector();
  MSKSTAB_DEMAND(e.body == n);
  std::vector<double> l;
  for (int i = 0; i + 1 < n; ++i) l.push_back(arm.chain.links[std::size_t(i)].length);
  l.push_back(e.point.norm());
  return l;
}

}  // namespace

std::vector<WorkspacePoint> workspace_grid(const model::ArmParameters& arm, double h, double band,
                                           model::Branch branch) {
  require_grid(arm, h, "spacing");
  return annulus_grid<WorkspacePoint>(std::abs(arm.L1 - arm.L2), arm.L1 + arm.L2, h,
                                      [&](const Vec2& x) -> std::optional<Vec2> {
                                        const Vec2 th = model::inverse_kinematics(arm, x, branch);
                                        if (std::abs(std::sin(th[1])) < band) return std::nullopt;
                                        return th;
                                      });
}

namespace {

// Two joints: L1 and L2 = two_joint_reach - L1 as lk-map has always taken them.
std::array<double, 2> two_joint_lengths(const model::PlanarArm& arm) {
  const double L1 = arm.chain.links[0].length;
  return {L1, two_joint_reach(arm) - L1};
}

}  // namespace

Reach chain_reach(const model::PlanarArm& arm) {
  if (arm.joints() == 2) {
    const auto [L1, L2] = two_joint_lengths(arm);
    return {std::abs(L1 - L2), L1 + L2};
  }
  const std::vector<double> l = reach_lengths(arm);  // one joint: the circle of radius l[0]
  double sum = 0, longest = 0;
  for (double v : l) {
    sum += v;
    longest = std::max(longest, v);
  }
  return {std::max(0.0, 2 * longest - sum), sum};
}

std::vector<ChainWorkspacePoint> workspace_grid_n(
    const model::PlanarArm& arm, double h, double band,
    const std::function<model::JointVector<double>(const Vec2&)>& posture) {
  MSKSTAB_DEMAND(arm.joints() >= 2);  // the plane the end point reaches (callers refuse one joint)
  const Reach r = chain_reach(arm);
  require_grid(r.max, h, "spacing");
  // The band's scale: L1 L2 for two joints, else the two longest lengths.
  double scale = 0;
  if (arm.joints() == 2) {
    const auto [L1, L2] = two_joint_lengths(arm);
    scale = band * L1 * L2;
  } else {
    std::vector<double> l = reach_lengths(arm);
    std::sort(l.begin(), l.end(), std::greater<>());
    scale = band * l[0] * l[1];
  }
  return annulus_grid<ChainWorkspacePoint>(
      r.min, r.max, h, [&](const Vec2& x) -> std::optional<model::JointVector<double>> {
        model::JointVector<double> th;
        try {
          th = posture(x);
        } catch (const InputError&) {
          return std::nullopt;  // the posture rule does not reach it (close to the annulus's edges)
        }
        const model::Frames<double> f = model::frames(arm.chain, th);
        const model::PointJacobian<double> J = model::jacobian(arm.chain, f);
        const double measure = arm.joints() == 2 ? std::abs(Mat2(J).determinant())
                                                 : std::sqrt(std::max(0.0, (J * J.transpose()).determinant()));
        if (measure < scale) return std::nullopt;
        return th;
      });
}

std::vector<ChainWorkspacePoint> to_chain_points(const std::vector<WorkspacePoint>& grid) {
  std::vector<ChainWorkspacePoint> out;
  out.reserve(grid.size());
  for (const WorkspacePoint& p : grid) {
    model::JointVector<double> theta(2);
    theta << p.theta[0], p.theta[1];
    out.push_back({p.x, theta});
  }
  return out;
}

std::vector<WorkspacePoint> workspace_grid(const model::PlanarArm& arm, double h, double band,
                                           const std::function<model::JointVector<double>(const Vec2&)>& posture) {
  MSKSTAB_DEMAND(arm.joints() == 2);
  std::vector<WorkspacePoint> out;
  for (const ChainWorkspacePoint& p : workspace_grid_n(arm, h, band, posture))
    out.push_back({p.x, Vec2(p.theta[0], p.theta[1])});
  return out;
}

double two_joint_reach(const model::PlanarArm& arm) {
  MSKSTAB_DEMAND(arm.joints() == 2);
  const model::BodyPoint e = arm.chain.effector();
  MSKSTAB_DEMAND(e.body == 2);
  return arm.chain.links[0].length + e.point.norm();
}

namespace {

template <class Model>
std::vector<LkResult> lk_map_of(const Model& m, const std::vector<WorkspacePoint>& grid, const LkGains& g, double T,
                                double radius, const sweep::SweepOptions& s) {
  return sweep::map<LkResult>(
      grid.size(),
      [&](std::size_t i, unsigned) {
        return lk_conditions_worst_case(m, grid[i].theta, radius, g, T);  // radius 0: B1 = I
      },
      s);
}

template <class Model>
std::optional<LkPoint> worst_lk_point_of(const Model& m, const std::vector<WorkspacePoint>& grid, double T) {
  std::optional<LkPoint> worst;
  double worst_a = std::numeric_limits<double>::infinity();
  for (const auto& p : grid) {
    const LkPoint q = lk_point(m, p.theta);
    const double a = q.lmin_Dx + q.lmin_Mx / (2 * T);
    if (a < worst_a) {
      worst_a = a;
      worst = q;
    }
  }
  return worst;
}

}  // namespace

std::vector<LkResult> lk_map(const model::ArmModel& m, const std::vector<WorkspacePoint>& grid, const LkGains& g,
                             double T, double radius, const sweep::SweepOptions& s) {
  return lk_map_of(m, grid, g, T, radius, s);
}
std::vector<LkResult> lk_map(const model::PlanarArm& arm, const std::vector<WorkspacePoint>& grid, const LkGains& g,
                             double T, double radius, const sweep::SweepOptions& s) {
  return lk_map_of(arm, grid, g, T, radius, s);
}
std::optional<LkPoint> worst_lk_point(const model::ArmModel& m, const std::vector<WorkspacePoint>& grid, double T) {
  return worst_lk_point_of(m, grid, T);
}
std::optional<LkPoint> worst_lk_point(const model::PlanarArm& arm, const std::vector<WorkspacePoint>& grid, double T) {
  return worst_lk_point_of(arm, grid, T);
}

std::vector<double> linspace(double a, double b, int n) {
  std::vector<double> v(n);
  for (int i = 0; i < n; ++i) v[i] = n == 1 ? a : a + (b - a) * i / (n - 1);
  return v;
}

bool lk_admissible(const LkPoint& p, const LkGains& g, double T) {
  const LkResult r = lk_conditions(p, g, T);
  return r.c26 > 0 && r.c27 > 0;
}

LkGainGrid lk_gain_grid(const LkPoint& target, const std::optional<LkPoint>& worst, const AnalysisOptions& o,
                        double T) {
  LkGainGrid g;
  g.kp_range = {o.kp_range.min, o.kp_range.max};
  g.kv_range = {o.kv_range.min, o.kv_range.max};
  g.kps = linspace(o.kp_range.min, o.kp_range.max, o.chart_points);
  g.kvs = linspace(o.kv_range.min, o.kv_range.max, o.chart_points);
  std::size_t n_target = 0, n_ws = 0;
  for (double kv : g.kvs)
    for (double kp : g.kps) {
      const LkGains gg{Vec2::Constant(kp), Vec2::Constant(kv)};
      const bool t_ok = lk_admissible(target, gg, T), w_ok = worst && lk_admissible(*worst, gg, T);
      g.at_target.push_back(t_ok);
      g.workspace.push_back(w_ok);
      n_target += t_ok;
      n_ws += w_ok;
    }
  const double n = static_cast<double>(g.kps.size() * g.kvs.size());
  g.fraction_at_target = n_target / n;
  g.fraction_workspace = n_ws / n;
  return g;
}

namespace {

// The gains and delay of one chart cell (x, y).
struct CellPoint {
  Vec2 kp, kv;
  double T;
};

// Spectral abscissa and the LK conditions at the target (and, when `workspace` is not null, over
// the workspace) on the grid xs x ys; `cell` maps a grid point to its gains and delay.
// `target` null: no LK columns (an arm of n != 2 joints, where (26)-(27) are not derived).
template <class System, class Jacobian, class Cell>
Chart chart_over(std::vector<double> xs, std::vector<double> ys, const System& base, const Jacobian& J,
                 const LkPoint* target, const std::vector<LkPoint>* workspace, const AnalysisOptions& o,
                 const sweep::SweepOptions& s, Cell cell) {
  Chart c;
  c.xs = std::move(xs);
  c.ys = std::move(ys);
  const std::size_t nx = c.xs.size(), n = nx * c.ys.size();
  // One cell's answers, computed where the sweep deals it and gathered (sweep::map).
  struct Answers {
    double spectral_abscissa;
    Verdict verdict;
    int collocation_points;
    bool lk_target, lk_workspace;
  };
  const RootOptions roots = stopping(o.roots, s.context.stop);
  const std::vector<Answers> a = sweep::map<Answers>(
      n,
      [&](std::size_t k, unsigned) {
        const CellPoint p = cell(c.xs[k % nx], c.ys[k / nx]);
        System y = with_gains(base, J, p.kp, p.kv);
        y.T = p.T;
        const Roots r = characteristic_roots(y, roots);
        Answers ans{r.complete ? r.spectral_abscissa : std::nan(""), r.verdict, r.collocation_points_used, false,
                    false};
        if (!target) return ans;
        const LkGains g{p.kp, p.kv};
        ans.lk_target = lk_admissible(*target, g, p.T);
        if (workspace) {
          bool all = !workspace->empty();
          for (const LkPoint& q : *workspace)
            if (!lk_admissible(q, g, p.T)) {
              all = false;
              break;
            }
          ans.lk_workspace = all;
        }
        return ans;
      },
      s);
  for (const Answers& x : a) {
    c.spectral_abscissa.push_back(x.spectral_abscissa);
    c.verdict.push_back(x.verdict);
    c.collocation_points.push_back(x.collocation_points);
    if (target) c.lk_target.push_back(x.lk_target);
    if (target && workspace) c.lk_workspace.push_back(x.lk_workspace);
  }
  return c;
}

// The two charts' grids and cells, for any system and Jacobian.
template <class System, class Jacobian>
Chart gain_chart_of(const System& base, const Jacobian& J, const LkPoint* target, const std::vector<LkPoint>* ws,
                    const AnalysisOptions& o, double T, const sweep::SweepOptions& s) {
  return chart_over(linspace(o.kp_range.min, o.kp_range.max, o.chart_points),
                    linspace(o.kv_range.min, o.kv_range.max, o.chart_points), base, J, target, ws, o, s,
                    [T](double kp, double kv) {
                      return CellPoint{Vec2::Constant(kp), Vec2::Constant(kv), T};
                    });
}
template <class System, class Jacobian>
Chart delay_chart_of(const System& base, const Jacobian& J, const LkPoint* target, double kv, const AnalysisOptions& o,
                     const sweep::SweepOptions& s) {
  return chart_over(linspace(o.delay_range.min, o.delay_range.max, o.chart_points),
                    linspace(o.kp_range.min, o.kp_range.max, o.chart_points), base, J, target, nullptr, o, s,
                    [kv](double T, double kp) {
                      return CellPoint{Vec2::Constant(kp), Vec2::Constant(kv), T};
                    });
}

}  // namespace

Chart gain_chart(const LinearDelaySystem& base, const Mat2& J, const LkPoint& target, const std::vector<LkPoint>& ws,
                 const AnalysisOptions& o, double T, const sweep::SweepOptions& s) {
  return gain_chart_of(base, J, &target, &ws, o, T, s);
}

Chart delay_chart(const LinearDelaySystem& base, const Mat2& J, const LkPoint& target, double kv,
                  const AnalysisOptions& o, const sweep::SweepOptions& s) {
  return delay_chart_of(base, J, &target, kv, o, s);
}

Chart gain_chart(const LinearDelaySystemX& base, const model::PointJacobian<double>& J, const AnalysisOptions& o,
                 double T, const sweep::SweepOptions& s) {
  return gain_chart_of(base, J, nullptr, nullptr, o, T, s);
}

Chart delay_chart(const LinearDelaySystemX& base, const model::PointJacobian<double>& J, double kv,
                  const AnalysisOptions& o, const sweep::SweepOptions& s) {
  return delay_chart_of(base, J, nullptr, kv, o, s);
}

}  // namespace mskstab::stability
