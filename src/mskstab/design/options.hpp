#pragma once
// Options of the design problems ([design] and [force_design] in the configuration).
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "mskstab/control/controller.hpp"
#include "mskstab/design/problem.hpp"
#include "mskstab/enum_names.hpp"
#include "mskstab/fields.hpp"
#include "mskstab/simulation/dde_options.hpp"
#include "mskstab/types.hpp"

namespace mskstab::design {

enum class Variables { Uniform, Diagonal, Force };  // (kp, kv, gamma) | (kp1, kp2, kv1, kv2, gamma) | (kp, kv, k_e[m])
enum class Criterion { Settling, Peak, Weighted };
enum class Aggregate { Worst, Mean };  // of the criterion and constraints over the design scenarios
enum class Solver { Nlopt, Ipopt };

// One start / target / delay the tuner simulates; an empty field is the configured scenario's.
struct DesignScenario {
  std::optional<Vec2> x0, x_d;  // [m]
  std::optional<double> delay;  // [s]
  template <class A>
  void describe(A& a) {
    a.optional_numbers("x0", x0, Doc("m", finite(), "start end point").with_example("[0.2, 0.4]"));
    a.optional_numbers("x_d", x_d, Doc("m", finite(), "target end point").with_example("[-0.2, 0.2]"));
    a.optional_number("delay", delay, Doc("s", non_negative(), "camera delay").with_example("0.35"));
  }
};

// [design.schedule]: the family and knots of `mskstab tune-schedule` (design/schedule_design.hpp).
struct ScheduleDesignOptions {
  control::ScheduleDriver driven_by = control::ScheduleDriver::Time;  // control/schedule.hpp
  std::vector<double> knots{0.0, 0.4, 0.8};                           // [s] (time)
  double error_scale = 0.05;                                          // e0 [m] (error)
  double soft_scale = 2.0;                                            // [N]
  double time_power = 3;  // q of the ipopt objective (simulation::SensitivityOptions)

  bool by_error() const { return driven_by == control::ScheduleDriver::Error; }
  // The abscissa's knots of the designed values: the times, or {0, 1} (far, near) of the blend.
  std::vector<double> levels() const { return by_error() ? control::blend_knots() : knots; }
  template <class A>
  void describe(A& a) {
    a.choice("driven_by", driven_by,
             {"",
              {},
              "the designed family: \"time\" (values at the knots) or \"error\" (far and near values of the "
              "error blend at error_scale)"});
    a.numbers("knots", knots,
              Doc("s", non_negative(),
                  "driven_by = \"time\": times of the designed schedule's knots, increasing, 1 to 10; the values at "
                  "the last are the final gains, certified by the stability constraint")
                  .with_example("[0.0, 0.3, 0.6, 1.0]"));
    a.number("error_scale", error_scale,
             {"m", open_closed(0, 1),
              "driven_by = \"error\": e0 of the blend (fixed); the near values are the final gains"});
    a.number("soft_scale", soft_scale,
             {"N", closed(1e-3, 100), "solver = \"ipopt\": scale of the soft maximum and minimum of the tensions"});
    a.number("time_power", time_power,
             {"", closed(0, 8),
              "solver = \"ipopt\": q of its objective int t^q phi(|x - x_d|) dt, phi the smooth excess over the "
              "settling band (docs/numerics.md); larger weighs the late error, as the settling time does"});
  }
  void validate() const;  // the knots' count and order
};

// [design.perturbation]: the perturbed arms the design is robust over (design_scenarios in
// design/tuning.hpp). Only the arm's dynamics are perturbed (each link's mass, inertia and joint
// viscosity); its geometry, and so the controller built on it (v_d, W, J, W+ J^T), stay nominal:
// the designed gains meet a plant whose inertial parameters are off.
struct PerturbationOptions {
  double fraction = 0.0;  // factors in [1 - fraction, 1 + fraction]; 0: the nominal arm only
  int draws = 2;          // perturbed arms beside the nominal one
  unsigned seed = 1;      // of the drawn factors (draws 3 on)
  template <class A>
  void describe(A& a) {
    a.number("fraction", fraction,
             {"", closed(0, 0.5),
              "each link's mass, inertia and joint viscosity scaled by factors in [1 - fraction, 1 + fraction] "
              "(the geometry, and so the controller, stay nominal); every design scenario runs on the nominal arm "
              "and on each perturbed one; 0: the nominal arm only"});
    a.integer("draws", draws,
              {"", closed(1, 100),
               "perturbed arms: the first with every factor 1 + fraction, the second with every factor 1 - "
               "fraction, the others with independent factors drawn with the seed"});
    a.integer("seed", seed, {"", closed(0, 4294967295.0), "seed of the drawn factors (std::mt19937_64)"});
  }
};

struct TuningOptions {
  Variables variables = Variables::Uniform;
  Range kp_range{1, 100};      // bounds of kp [N/m]
  Range kv_range{0.5, 30};     // bounds of kv [N s/m]
  Range gamma_range{20, 400};  // bounds of gamma [N]
  Range k_e_range{0, 500};     // bounds of each entry of k_e (variables = "force") [N]
  Criterion criterion = Criterion::Settling;
  double settle_eps = 1e-3;     // settling band of the criterion [m]: 1 mm or 5 mm
  double settle_margin = 0.01;  // the tuner demands the band shrunk by this fraction, so that a
                                // trajectory grazing the band edge (where t_s jumps) is not chosen
                                // on the strength of the tuner's integration error, in [0, 0.5)
  double peak_max = std::numeric_limits<double>::infinity();      // criterion "settling": peak <= this [N]
  double settling_max = std::numeric_limits<double>::infinity();  // criterion "peak": t_s <= this [s]
  std::array<double, 2> weights{1.0, 1.0};                        // "weighted": w_t t_s / t_f + w_p peak / 100 N
  bool no_clamp = true;                    // constraint: demanded tension >= clamp_margin throughout
  double clamp_margin = 0.0;               // [N]
  bool stability = true;                   // constraint: spectral abscissa of the linearisation <= -decay_margin
  double decay_margin = 0.5;               // sigma [1/s]
  bool lk_at_target = false;               // constraint: (26) and (27) at the target
  Aggregate aggregate = Aggregate::Worst;  // robust criterion over scenarios
  std::vector<DesignScenario> scenarios;   // empty: the configured scenario
  PerturbationOptions perturbation;        // perturbed arms each scenario also runs on
  simulation::Method method = simulation::Method::Rk4;  // simulator used inside the tuner
  double step = 0.005;  // its RK4 step [s] (4.3e-7 m from a 1e-13 run on the paper scenario)
  Solver solver = Solver::Nlopt;
  NloptOptions nlopt;
  IpoptOptions ipopt;
  int pareto_points = 11;             // epsilon-constraint points of `mskstab pareto`
  Range pareto_peak_range{180, 380};  // range of peak_max [N]
  bool pareto_warm_start = true;      // each point from the previous feasible one; false: independent points
  ScheduleDesignOptions schedule;
  void validate() const;

  template <class A>
  void describe(A& a) {
    a.choice("variables", variables,
             {"",
              {},
              "\"uniform\" (kp, kv, gamma), \"diagonal\" (kp1, kp2, kv1, kv2, gamma), \"force\" (kp, kv, k_e: one "
              "entry per muscle)"});
    a.range("kp_range", kp_range, {"N/m", open_closed(0, control::kMaxKp), "bounds of kp"});
    a.range("kv_range", kv_range, {"N s/m", open_closed(0, control::kMaxKv), "bounds of kv"});
    a.range("gamma_range", gamma_range, {"N", open_closed(0, control::kMaxForce), "bounds of gamma"});
    a.range("k_e_range", k_e_range,
            {"N", closed(-control::kMaxForce, control::kMaxForce),
             "bounds of each entry of k_e with variables = \"force\""});
    a.choice("criterion", criterion,
             {"", {}, "\"settling\" (t_s), \"peak\" (peak tension) or \"weighted\" (w_t t_s/t_f + w_p peak/100 N)"});
    a.number("settle_eps", settle_eps, {"m", positive(), "band of the settling criterion"});
    a.number("settle_margin", settle_margin,
             {"", half_open(0, 0.5), "the tuner demands the band shrunk by this fraction (robust to t_s jumps)"});
    a.number("peak_max", peak_max,
             Doc("N", positive().or_infinite("no bound"),
                 "criterion \"settling\": peak tension <= this (epsilon constraint)")
                 .with_example("235.0"));
    a.number("settling_max", settling_max,
             Doc("s", positive().or_infinite("no bound"), "criterion \"peak\": t_s <= this").with_example("1.6"));
    a.numbers("weights", weights, {"", non_negative().with_note("not both 0"), "criterion \"weighted\": w_t, w_p"});
    a.boolean("no_clamp", no_clamp,
              {"", {}, "constraint: demanded tension >= clamp_margin throughout (the clamp never acts)"});
    a.number("clamp_margin", clamp_margin, {"N", finite(), "margin of the no-clamp constraint"});
    a.boolean("stability", stability,
              {"", {}, "constraint: certified spectral abscissa of the linearisation <= -decay_margin"});
    a.number("decay_margin", decay_margin, {"1/s", non_negative(), "least decay rate of the stability constraint"});
    a.boolean("lk_at_target", lk_at_target, {"", {}, "constraint: the paper's (26) and (27) at the target"});
    a.choice("aggregate", aggregate, {"", {}, "over [[design.scenarios]]: \"worst\" or \"mean\""});
    a.choice("method", method, {"", {}, "simulator inside the tuner: \"rk4\" or \"dopri5\""});
    a.number("step", step, {"s", positive(), "its RK4 step (best.json re-simulates the result with dopri5 at 1e-10)"});
    a.choice("solver", solver, {"", {}, "\"nlopt\" (global + local polish) or \"ipopt\" (smooth reformulation)"});
    a.integer("pareto_points", pareto_points, {"", closed(2, 1000), "epsilon-constraint points of mskstab pareto"});
    a.range("pareto_peak_range", pareto_peak_range, {"N", positive(), "range of the peak-tension bound P_max"});
    a.boolean("pareto_warm_start", pareto_warm_start,
              {"",
               {},
               "start each point from the previous feasible one (a chain); false: every point from the "
               "configured gains, solved independently on every core and MPI process"});
    a.table("nlopt", "solver = \"nlopt\": NLopt's global stage and local polish", [&](auto& t) { nlopt.describe(t); });
    a.table("ipopt", "solver = \"ipopt\"", [&](auto& t) { ipopt.describe(t); });
    a.table("schedule", "mskstab tune-schedule: the knots of the designed gain schedule",
            [&](auto& t) { schedule.describe(t); });
    a.table("perturbation", "robust tuning: the arm's dynamics perturbed (mass, inertia and viscosity of each link)",
            [&](auto& t) { perturbation.describe(t); });
    a.tables("scenarios", scenarios, "robust tuning: any number of start/target/delay triples (default: [scenario])",
             [](auto& t, DesignScenario& s) { s.describe(t); });
  }
};

// The internal-force design (Ipopt b): minimise sum_t 1^T v_t, v_t = (I - W+ W)(theta_t) k_e, subject
// to v_t >= v_min and K_ff,t - kappa I positive semidefinite at every target t.
struct ForceDesignOptions {
  double v_min = 10.0;        // [N], >= 0
  double kappa = 1.0;         // least feedforward stiffness [N m/rad], > 0
  double k_bound = 5000;      // |k_e,i| <= this [N]
  std::vector<Vec2> targets;  // empty: the configured target
  Solver solver = Solver::Ipopt;
  void validate() const;

  template <class A>
  void describe(A& a) {
    a.number("v_min", v_min, {"N", closed(0, control::kMaxForce), "least internal force v_d in every muscle"});
    a.number("kappa", kappa,
             {"N m/rad", positive(), "least feedforward stiffness: K_ff - kappa I positive semidefinite"});
    a.number("k_bound", k_bound, {"N", open_closed(0, control::kMaxForce), "|k_e,i| <= this"});
    a.choice("solver", solver, {"", {}, "\"ipopt\" (exact derivatives and Hessian) or \"nlopt\" (LD_SLSQP)"});
    a.points(
        "targets", targets,
        Doc("m", finite(), "targets of the design; absent = scenario.x_d").with_example("[[-0.2, 0.2], [-0.1, 0.3]]"));
  }
};

}  // namespace mskstab::design

MSKSTAB_ENUM_NAMES(mskstab::design::Variables, {mskstab::design::Variables::Uniform, "uniform"},
                   {mskstab::design::Variables::Diagonal, "diagonal"}, {mskstab::design::Variables::Force, "force"});
MSKSTAB_ENUM_NAMES(mskstab::design::Criterion, {mskstab::design::Criterion::Settling, "settling"},
                   {mskstab::design::Criterion::Peak, "peak"}, {mskstab::design::Criterion::Weighted, "weighted"});
MSKSTAB_ENUM_NAMES(mskstab::design::Aggregate, {mskstab::design::Aggregate::Worst, "worst"},
                   {mskstab::design::Aggregate::Mean, "mean"});
MSKSTAB_ENUM_NAMES(mskstab::design::Solver, {mskstab::design::Solver::Nlopt, "nlopt"},
                   {mskstab::design::Solver::Ipopt, "ipopt"});
