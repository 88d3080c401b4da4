#pragma once
// Gain tuning against simulated outcomes (settling time, peak tension), with constraints on clamp
// activity, local exact stability and optionally the paper's LK conditions; robust over scenarios.
#include <functional>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "mskstab/design/options.hpp"
#include "mskstab/design/problem.hpp"
#include "mskstab/io/config.hpp"

namespace mskstab::design {

// The gains a decision vector stands for.
control::Gains decode(const TuningOptions& o, const Vector& x);
std::vector<std::string> variable_names(const TuningOptions& o);

// What one decision vector does, aggregated over the scenarios.
struct DesignPoint {
  control::Gains gains;
  bool valid = true;            // false when the gains are rejected (e.g. v_d not positive)
  std::string reason;
  double settling_time = 0;     // t_s(settle_eps), penalised when not settled [s]
  std::optional<double> settling_time_1mm, settling_time_5mm;
  double peak_tension = 0, min_demanded_tension = 0;
  double spectral_abscissa = 0;
  double c26 = 0, c27 = 0;
  double itse = 0;              // integral of t |x - x_d|^2 [m^2 s^2]
  double smooth_peak = 0, smooth_min = 0;  // smooth max / min of the tensions [N]
  std::string status;           // worst status over the scenarios
};

class Tuner {
 public:
  Tuner(const io::Config& base, TuningOptions options);
  DesignPoint evaluate(const Vector& x);         // cached on x
  Problem problem();                             // the NLP for the configured solver
  SolverSummary solve();                         // problem() with the configured back end
  const TuningOptions& options() const { return o_; }
  std::size_t simulations() const { return simulations_; }
  // Called about once a second during evaluate(), with the number of simulations so far.
  std::function<void(std::size_t)> progress;

 private:
  io::Config base_;
  TuningOptions o_;
  std::vector<DesignScenario> scenarios_;
  std::vector<std::pair<Vector, DesignPoint>> cache_;
  std::size_t simulations_ = 0;
  simulation::Simulator sim_;
  double last_report_ = 0;
};

// The start vector for the paper's FB+FF gains (clamped into the bounds).
Vector paper_start(const TuningOptions& o, const io::Config& c);

struct ForceDesign {
  Vec6 k_e;
  std::vector<Vec6> v_d;               // per target
  std::vector<Vec2> stiffness_eigenvalues;  // per target
  double total_force = 0;              // sum over targets of sum_i v_d,i [N]
  double uniform_gamma = 0;            // least gamma of k_e = gamma [1..1] meeting the same constraints
  double uniform_total_force = 0;
  SolverSummary summary;
};

Problem force_problem(const model::ArmModel& model, const std::vector<Vec2>& thetas, const ForceDesignOptions& o);
ForceDesign design_force(const model::ArmModel& model, const std::vector<Vec2>& thetas, const ForceDesignOptions& o);

}  // namespace mskstab::design
