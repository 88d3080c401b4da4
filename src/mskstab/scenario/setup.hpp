#pragma once
// The scenario layer: one validated, typed description of the arm, its muscles, the controller, the
// reaching task and the solver (the [arm], [muscles], [controller], [scenario] and [solver] sections
// of a configuration file), and the typed inputs the analyses take, built from it: the arm model
// and the simulator's Scenario (from which stability::linearize gives the linearisation). Sweeps and
// tuners vary it through plain setters; files and `--set` strings are io's business.
#include <optional>
#include <string>
#include <vector>

#include "mskstab/control/controller.hpp"
#include "mskstab/enum_names.hpp"
#include "mskstab/fields.hpp"
#include "mskstab/model/arm_model.hpp"
#include "mskstab/model/planar_arm.hpp"
#include "mskstab/simulation/chain_simulator.hpp"
#include "mskstab/simulation/simulator.hpp"

namespace mskstab::scenario {

// Which muscles: docs/model.md's attachment table (q5 corrected), eq. (4) exactly as printed, or six
// attachment points of the user's.
enum class Arrangement { Default, PaperPrinted, Custom };

struct MuscleOptions {
  Arrangement arrangement = Arrangement::Default;
  model::MuscleTable table;                     // Table II [m] (default and paper-printed)
  std::vector<model::MuscleAttachment> custom;  // exactly six for Arrangement::Custom
  template <class A>
  void describe(A& a) {
    a.choice("arrangement", arrangement,
             {"",
              {},
              "\"default\" (docs/model.md's attachment table, q5 corrected), "
              "\"paper-printed\" (eq. (4) as printed) or \"custom\" (six [[muscles.custom]])"});
    table.describe(a);
    a.tables("custom", custom,
             "a straight muscle from a point on one body to a point on another "
             "(\"base\", \"link1\", \"link2\"; points in that body's frame [m])",
             [](auto& t, model::MuscleAttachment& m) { m.describe(t); });
  }
};

// A muscle of an arm of your own ([[arm.muscles]]): a name and its path (model::MusclePath).
struct CustomMuscle {
  std::string name;  // empty: "muscle<k>"
  model::MusclePath path;
  template <class A>
  void describe(A& a) {
    a.text("name", name, {"", {}, "the muscle's name (default: muscle<k>, k its place in the list)"});
    path.describe(a);
  }
};

// The reaching task (Table III).
struct ScenarioOptions {
  Vec2 x0{0.2, 0.4};                         // start end point [m]
  Vec2 x_d{-0.2, 0.2};                       // target end point [m]
  double t_final = 2.5;                      // simulated time [s], > 0
  model::Branch branch = model::Branch::Up;  // elbow branch of both ends
  double settle_eps = 1e-3;                  // error band of the status "settled" [m], > 0
  // The reference posture of the posture rule (model::reaching_posture) on an arm other than the
  // paper's [rad], one angle per joint; by default the arm's own.
  std::optional<std::vector<double>> posture;
  template <class A>
  void describe(A& a) {
    a.numbers("x0", x0, {"m", finite().with_note("and reachable"), "start end point"});
    a.numbers("x_d", x_d, {"m", finite().with_note("and reachable"), "target end point"});
    a.number("t_final", t_final, {"s", positive(), "simulated time"});
    a.choice("branch", branch, {"", {}, "elbow branch: \"up\" (theta2 in (0, pi)) or \"down\""});
    a.number("settle_eps", settle_eps,
             {"m", positive(), "error band for the status \"settled\" (1 mm and 5 mm are always reported)"});
    a.optional_numbers("posture", posture,
                       Doc("rad", finite(),
                           "reference posture of an arm other than the paper's: x0 and x_d are reached in the posture "
                           "nearest to it (one angle per joint; default: the arm's)")
                           .with_example("[0.0, 1.5708, 0.0]"));
  }
};

struct Setup {
  // Which arm: the paper's (Table I below and [muscles]), another preset, or a MuJoCo model.
  model::ArmPreset arm_preset = model::ArmPreset::Paper;  // arm.preset
  std::string arm_mjcf;                                   // arm.mjcf: a MuJoCo model's file
  std::optional<model::PlanarArm> imported_arm;           // read from arm.mjcf by io::load_config
  std::vector<model::Link> arm_links;                     // [[arm.links]]: an arm of your own
  std::vector<CustomMuscle> arm_muscles;                  // [[arm.muscles]]: its muscles
  std::optional<Vec2> arm_end_point;                      // arm.end_point: on its last link; default the tip
  std::optional<std::vector<double>> arm_posture;         // arm.posture: its reference posture
  model::ArmParameters arm;                               // Table I
  MuscleOptions muscles;                                  // Table II
  control::ControllerOptions controller;                  // Table IV
  ScenarioOptions scenario;                               // Table III
  simulation::SimulationOptions solver;

  // Every rule of every field, each message naming its configuration key.
  void validate() const;

  template <class A>
  void describe(A& a) {
    a.table("arm", "Table I", [&](auto& t) {
      t.choice("preset", arm_preset,
               {"",
                {},
                "\"paper\" (Table I with [muscles]), \"two-link-4\", \"two-link-8\" or \"three-link-10\" "
                "(docs/arms.md); the Table I keys below and [muscles] are the paper's arm only"});
      t.text("mjcf", arm_mjcf,
             {"", {}, "a MuJoCo model (MJCF) of a planar arm, relative to the configuration file; replaces preset"});
      arm.describe(t);
      t.tables("links", arm_links,
               "a link of an arm of your own, from the base outwards; with [[arm.muscles]], replaces arm.preset "
               "(docs/arms.md)",
               [](auto& u, model::Link& l) { l.describe(u); });
      t.tables("muscles", arm_muscles,
               "a muscle of that arm: a path from its origin through via points to its insertion, each point "
               "fixed on a body",
               [](auto& u, CustomMuscle& m) { m.describe(u); });
      t.optional_numbers("end_point", arm_end_point,
                         Doc("m", closed(-model::kMaxLength, model::kMaxLength),
                             "the end point of an arm of your own, in its last link's frame (default: the tip, "
                             "(length, 0))")
                             .with_example("[0.25, 0.0]"));
      t.optional_numbers("posture", arm_posture,
                         Doc("rad", finite(),
                             "the reference posture of an arm of your own, one angle per joint (default: 0, pi/2, "
                             "0, ...); scenario.posture replaces it for one run")
                             .with_example("[0.0, 1.5708, 0.0]"));
    });
    a.table("muscles", "Table II, per j = 1..4 [m]; a single number sets all four",
            [&](auto& t) { muscles.describe(t); });
    a.table("controller", "eq. (11)-(16)", [&](auto& t) { controller.describe(t); });
    a.table("scenario", "Table III", [&](auto& t) { scenario.describe(t); });
    a.table("solver", "the delay-differential solver", [&](auto& t) { solver.describe(t); });
  }

  // What sweeps and tuners vary. Each returns *this; nothing is validated until a build_* call.
  Setup& set_controller(control::ControllerKind kind) {
    controller.kind = kind;
    return *this;
  }
  Setup& set_gains(control::ControllerKind kind, const control::Gains& g) {
    gains(kind) = g;
    return *this;
  }
  Setup& set_delay(double T) {
    controller.delay = T;
    return *this;
  }
  Setup& set_target(const Vec2& x_d) {
    scenario.x_d = x_d;
    return *this;
  }
  Setup& set_start(const Vec2& x0) {
    scenario.x0 = x0;
    return *this;
  }
  Setup& set_arrangement(Arrangement a) {
    muscles.arrangement = a;
    return *this;
  }
  control::Gains& gains(control::ControllerKind kind) { return const_cast<control::Gains&>(controller.gains_of(kind)); }
};

// The paper's setup: Tables I-IV with docs/model.md's corrections (a default-constructed Setup).
Setup paper_setup();

// Whether the setup's arm is another than the paper's two-link six-muscle arm (arm.preset,
// arm.mjcf or [[arm.links]]): then only what takes any arm runs on it (simulate, inspect, mjcf, roots, chart,
// potential, basin, tune, pareto, design-force; lk-map on two joints), and the others' build_model throws InputError saying so.
bool uses_planar_arm(const Setup& setup);
// Throws InputError, naming arm.preset, arm.mjcf or [[arm.links]], when the setup's arm is another than the paper's:
// for what takes the paper's arm only (build_model, target_angles, start_angles call it).
void require_paper_arm(const Setup& setup);
// The key that chose the arm, for messages: arm.preset = "three-link-10", arm.mjcf = "arm.xml" or
// [[arm.links]] (3 links).
std::string arm_key(const Setup& setup);
// The setup's arm as a chain: the imported model, the arm of [[arm.links]] and [[arm.muscles]] (named
// "custom", its posture model::default_posture), the preset, or the paper's arm (for "paper", with
// its [arm] and [muscles]; paper-printed throws InputError).
model::PlanarArm build_planar_arm(const Setup& setup);
// The posture of that arm reaching x (the posture rule, model::reaching_posture, from
// scenario.posture or the arm's own posture, its joints after the first negated for branch
// "down"); errors name `key` or scenario.posture.
model::JointVector<double> planar_posture(const Setup& setup, const model::PlanarArm& arm, const Vec2& x,
                                          const std::string& key);
// The reaching task on that arm: the posture rule from scenario.posture (or the arm's posture, its
// joints after the first negated for branch "down") reaches x_d and x0; the controller resolved
// at theta_d. Errors name scenario.x_d, scenario.x0, scenario.posture or the controller's keys.
simulation::ChainScenario build_chain_scenario(const Setup& setup);
// The same with the arm built from the setup already (a tuner's, which changes gains, delays and ends,
// not the arm).
simulation::ChainScenario build_chain_scenario(const Setup& setup, const model::PlanarArm& arm);

// Builds the setup's scenario on its arm, the paper's (build_scenario) or another
// (build_chain_scenario), and throws their InputError: whether the setup can run.
void validate_scenario(const Setup& setup);
// The setup's scenario run once on its arm, its solver options validated (simulation::simulate or
// the chain's simulator).
simulation::Outcome simulate(const Setup& setup, const StopToken& stop = {});

// The arm model of the setup (validated).
model::ArmModel build_model(const Setup& setup);
// Model, controller resolved at the target, start configuration and solver options (validated).
// Throws InputError for an unreachable start or target, a rank-deficient W or a non-positive v_d.
simulation::Scenario build_scenario(const Setup& setup);
// The same with an arm model already built from the setup's arm and muscles (a tuner's or a
// sweep's, which change gains, delays and ends, not the arm).
simulation::Scenario build_scenario(const Setup& setup, const model::ArmModel& model);
// The controller at the configured target; errors name the setup's field (scenario.x_d,
// controller.fbff.gamma).
control::Controller build_controller(const Setup& setup, const model::ArmModel& model);
// The joint angles of the configured target and start on the configured branch; an unreachable
// one is a FieldError naming scenario.x_d or scenario.x0.
Vec2 target_angles(const Setup& setup);
Vec2 start_angles(const Setup& setup);

}  // namespace mskstab::scenario

MSKSTAB_ENUM_NAMES(mskstab::scenario::Arrangement, {mskstab::scenario::Arrangement::Default, "default"},
                   {mskstab::scenario::Arrangement::PaperPrinted, "paper-printed"},
                   {mskstab::scenario::Arrangement::Custom, "custom"});
