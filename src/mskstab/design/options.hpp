#pragma once
// Options of the design problems ([design] and [design.force] in the configuration).
#include <limits>
#include <string>
#include <vector>

#include "mskstab/design/problem.hpp"
#include "mskstab/simulation/dde_solver.hpp"
#include "mskstab/types.hpp"

namespace mskstab::design {

enum class Variables { Uniform, Diagonal, Force };  // (kp, kv, gamma) | (kp1, kp2, kv1, kv2, gamma) | (kp, kv, k_e[6])
enum class Criterion { Settling, Peak, Weighted };

struct DesignScenario {
  Vec2 x0, x_d;
  double delay;
};

struct TuningOptions {
  Variables variables = Variables::Uniform;
  double kp_min = 1, kp_max = 100;       // [N/m]
  double kv_min = 0.5, kv_max = 30;      // [N s/m]
  double gamma_min = 20, gamma_max = 400;  // [N]
  double k_e_min = 0, k_e_max = 500;     // [N], each entry (variables = "force")
  Criterion criterion = Criterion::Settling;
  double settle_eps = 1e-3;   // settling band of the criterion [m]: 1 mm or 5 mm
  double settle_margin = 0.01;  // the tuner demands the band shrunk by this fraction, so that a
                                // trajectory grazing the band edge (where t_s jumps) is not chosen
                                // on the strength of the tuner's integration error, in [0, 0.5)
  double peak_max = std::numeric_limits<double>::infinity();      // criterion "settling": peak <= this [N]
  double settling_max = std::numeric_limits<double>::infinity();  // criterion "peak": t_s <= this [s]
  double weight_time = 1.0, weight_peak = 1.0;  // "weighted": w_t t_s / t_f + w_p peak / 100 N
  bool no_clamp = true;       // constraint: demanded tension >= clamp_margin throughout
  double clamp_margin = 0.0;  // [N]
  bool stability = true;      // constraint: spectral abscissa of the linearisation <= -decay_margin
  double decay_margin = 0.5;  // sigma [1/s]
  bool lk_at_target = false;  // constraint: (26) and (27) at the target
  bool worst_case = true;     // robust criterion over scenarios: worst (true) or mean
  std::vector<DesignScenario> scenarios;  // empty: the configured scenario
  simulation::Method method = simulation::Method::Rk4;  // simulator used inside the tuner
  double step = 0.005;        // its RK4 step [s] (4.3e-7 m from a 1e-13 run on the paper scenario)
  std::string solver = "nlopt";  // "nlopt" | "ipopt"
  NloptOptions nlopt;
  IpoptOptions ipopt;
  int pareto_points = 11;     // epsilon-constraint points of `mskstab pareto`
  double pareto_peak_min = 180, pareto_peak_max = 380;  // range of peak_max [N]
  void validate() const;
};

// The internal-force design (Ipopt b): minimise sum_t 1^T v_t, v_t = (I - W+ W)(theta_t) k_e, subject
// to v_t >= v_min and K_ff,t - kappa I positive semidefinite at every target t.
struct ForceDesignOptions {
  double v_min = 10.0;   // [N], >= 0
  double kappa = 1.0;    // least feedforward stiffness [N m/rad], > 0
  double k_bound = 5000; // |k_e,i| <= this [N]
  std::vector<Vec2> targets;  // empty: the configured target
  std::string solver = "ipopt";
  void validate() const;
};

}  // namespace mskstab::design
