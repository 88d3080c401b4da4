#include "mskstab/scenario/setup.hpp"

#include <array>

#include <fmt/format.h>

#include "mskstab/error.hpp"

namespace mskstab::scenario {

namespace {

// Whether the setup describes an arm of its own ([[arm.links]], [[arm.muscles]]).
bool own_arm(const Setup& s) {
  return !s.arm_links.empty() || !s.arm_muscles.empty() || s.arm_end_point || s.arm_posture;
}

// The cost of one simulation, bounded before it starts: a value that would make a count overflow or
// exhaust memory is rejected with the key to change.
void require_bounded_run(const Setup& s) {
  const double tf = s.scenario.t_final, T = s.controller.delay;
  const simulation::DdeOptions& d = s.solver;
  const double breakpoints = (T > 0 ? tf / T : 0) + (s.controller.camera_rate > 0 ? tf * s.controller.camera_rate : 0);
  require(
      T == 0 || tf / T <= simulation::kMaxBreakpoints,
      "Invalid controller: controller.delay = {} s makes {:.3g} delay intervals over scenario.t_final = {} s; at most "
      "{:g}: raise controller.delay or lower scenario.t_final.",
      T, tf / T, tf, simulation::kMaxBreakpoints);
  require(
      tf * s.controller.camera_rate <= simulation::kMaxBreakpoints,
      "Invalid controller: controller.camera_rate = {} Hz makes {:.3g} camera frames over scenario.t_final = {} s; at "
      "most {:g}: lower controller.camera_rate or scenario.t_final.",
      s.controller.camera_rate, tf * s.controller.camera_rate, tf, simulation::kMaxBreakpoints);
  if (d.method == simulation::Method::Rk4) {
    const double steps = tf / d.step + breakpoints;
    require(steps <= static_cast<double>(d.max_steps),
            "Invalid solver: solver.step = {} s makes {:.3g} RK4 steps over scenario.t_final = {} s, above "
            "solver.max_steps = {}: raise solver.step (or solver.max_steps, at most {:g}).",
            d.step, steps, tf, d.max_steps, simulation::kMaxStepsBound);
  }
  require(tf / s.solver.sample <= simulation::kMaxSamples,
          "Invalid solver: solver.sample = {} s makes {:.3g} samples of the trajectory over scenario.t_final = {} s; "
          "at most "
          "{:g}: raise solver.sample.",
          s.solver.sample, tf / s.solver.sample, tf, simulation::kMaxSamples);
}

}  // namespace

void Setup::validate() const {
  from_root([&] {
    validate_fields(*this);
    within("arm", [&] { arm.validate(); });
    require(
        muscles.arrangement != Arrangement::Custom || muscles.custom.size() == 6,
        "Invalid muscles: muscles.arrangement = \"custom\" needs exactly six [[muscles.custom]] entries (found {}).",
        muscles.custom.size());
    within("solver", [&] { solver.validate(controller.delay); });
    const bool own = own_arm(*this);
    require(!own || (arm_preset == model::ArmPreset::Paper && arm_mjcf.empty()),
            "Invalid arm: the keys of an arm of your own ([[arm.links]], [[arm.muscles]], arm.end_point, arm.posture) "
            "and {} describe two arms; give one of them.",
            arm_mjcf.empty() ? fmt::format("arm.preset = \"{}\"", mskstab::to_string(arm_preset))
                             : fmt::format("arm.mjcf = \"{}\"", arm_mjcf));
    require(!own || !arm_links.empty(),
            "Invalid arm: {} without [[arm.links]]; they describe an arm of your own, which needs its links and "
            "muscles.",
            !arm_muscles.empty() ? "[[arm.muscles]]"
            : arm_end_point      ? "arm.end_point"
                                 : "arm.posture");
    require(!scenario.posture || uses_planar_arm(*this),
            "Invalid scenario: scenario.posture is the reference posture of an arm other than the paper's (arm.preset, "
            "arm.mjcf, [[arm.links]]); the paper's arm takes scenario.branch.");
    if (!uses_planar_arm(*this))  // another arm checks k_e against its muscles (control::chain_feedforward_vector)
      for (control::ControllerKind kind : {control::ControllerKind::FbFf, control::ControllerKind::Ff}) {
        const auto& k_e = controller.gains_of(kind).k_e;
        require(!k_e || k_e->size() == 6,
                "Invalid controller: controller.{}.k_e has {} entries; the paper's arm has six muscles (one entry per "
                "muscle).",
                mskstab::to_string(kind), k_e ? k_e->size() : 0);
      }
    require_bounded_run(*this);
  });
}

namespace {
Vec2 end_angles(const Setup& s, const Vec2& x, const std::string& key) {
  require_paper_arm(s);
  return from_root([&] { return model::inverse_kinematics(s.arm, x, s.scenario.branch, key); });
}
}  // namespace

Vec2 target_angles(const Setup& s) { return end_angles(s, s.scenario.x_d, "scenario.x_d"); }
Vec2 start_angles(const Setup& s) { return end_angles(s, s.scenario.x0, "scenario.x0"); }

Setup paper_setup() { return Setup{}; }

bool uses_planar_arm(const Setup& s) {
  return s.arm_preset != model::ArmPreset::Paper || !s.arm_mjcf.empty() || own_arm(s);
}

std::string arm_key(const Setup& s) {
  if (own_arm(s)) return fmt::format("[[arm.links]] ({} links)", s.arm_links.size());
  return s.arm_mjcf.empty() ? fmt::format("arm.preset = \"{}\"", mskstab::to_string(s.arm_preset))
                            : fmt::format("arm.mjcf = \"{}\"", s.arm_mjcf);
}

void require_paper_arm(const Setup& s) {
  require(!uses_planar_arm(s),
          "Invalid arm: {}; this analysis takes the paper's two-link six-muscle arm (arm.preset = \"paper\") only so "
          "far; `mskstab simulate`, `inspect`, `mjcf`, `roots`, `chart`, `potential`, `basin`, `tune`, `pareto` "
          "and `design-force` take any arm, `lk-map` any two-joint arm (docs/arms.md).",
          arm_key(s));
}

model::ArmModel build_model(const Setup& s) {
  s.validate();
  require_paper_arm(s);
  model::ArmModel m;
  m.arm = s.arm;
  switch (s.muscles.arrangement) {
    case Arrangement::Default:
      m.muscles = model::default_arrangement(s.arm, s.muscles.table);
      break;
    case Arrangement::PaperPrinted:
      m.muscles = model::paper_printed_arrangement(s.arm, s.muscles.table);
      break;
    case Arrangement::Custom: {
      std::array<model::MuscleAttachment, 6> att;
      std::copy(s.muscles.custom.begin(), s.muscles.custom.end(), att.begin());
      m.muscles = model::arrangement_from_attachments("custom", s.arm, att);
      break;
    }
  }
  return m;
}

simulation::Scenario build_scenario(const Setup& s) { return build_scenario(s, build_model(s)); }

model::PlanarArm build_planar_arm(const Setup& s) {
  s.validate();
  if (!s.arm_mjcf.empty()) {
    require(s.imported_arm.has_value(), "Invalid arm: arm.mjcf = \"{}\" has not been read.", s.arm_mjcf);
    return *s.imported_arm;
  }
  if (own_arm(s)) {
    model::PlanarArm a;
    a.name = "custom";
    a.chain.links = s.arm_links;
    for (std::size_t k = 0; k < s.arm_muscles.size(); ++k) {
      a.muscles.push_back(s.arm_muscles[k].path);
      a.muscle_names.push_back(s.arm_muscles[k].name.empty() ? fmt::format("muscle{}", k + 1) : s.arm_muscles[k].name);
    }
    a.posture = s.arm_posture ? *s.arm_posture : model::default_posture(a.chain.joints());
    if (s.arm_end_point) a.chain.end_point = {a.chain.joints(), *s.arm_end_point};
    from_root([&] {
      within("arm", [&] {
        model::require_muscle_names(  // the names by their keys (the defaults, muscle<k>, included)
            a.muscle_names, [](std::size_t k) { return fmt::format("muscles[{}].name", k + 1); },
            [](std::size_t j) { return fmt::format("arm.muscles[{}]", j + 1); });
        a.validate();
      });
    });
    return a;
  }
  if (s.arm_preset != model::ArmPreset::Paper) return model::preset_arm(s.arm_preset);
  return from_root([&] {
    Setup paper = s;
    paper.arm_preset = model::ArmPreset::Paper;
    return within("muscles", [&] { return model::planar_arm_of(build_model(paper)); });
  });
}

model::JointVector<double> planar_posture(const Setup& s, const model::PlanarArm& arm, const Vec2& x,
                                          const std::string& key) {
  const int n = arm.joints();
  model::JointVector<double> reference(n);
  if (s.scenario.posture) {
    require_field(s.scenario.posture->size() == std::size_t(n), "scenario.posture",
                  " has {} angles; the arm \"{}\" has {} joints.", s.scenario.posture->size(), arm.name, n);
    for (int i = 0; i < n; ++i) reference[i] = (*s.scenario.posture)[i];
  } else {
    for (int i = 0; i < n; ++i)
      reference[i] = (i > 0 && s.scenario.branch == model::Branch::Down ? -1 : 1) * arm.posture[i];
  }
  const model::JointVector<double> theta = from_root([&] { return model::reaching_posture(arm, x, reference, key); });
  // Two joints: the posture rule keeps the reference's elbow branch by construction (closed form).
  from_root([&] {
    within("arm", [&] {
      model::require_paths_sound(arm.chain, arm.muscles, theta, fmt::format("at the posture reaching {}", key));
    });
  });
  return theta;
}

simulation::ChainScenario build_chain_scenario(const Setup& s) { return build_chain_scenario(s, build_planar_arm(s)); }

simulation::ChainScenario build_chain_scenario(const Setup& s, const model::PlanarArm& arm) {
  s.validate();
  simulation::ChainScenario sc;
  sc.arm = arm;
  const model::JointVector<double> theta_d = planar_posture(s, sc.arm, s.scenario.x_d, "scenario.x_d");
  sc.theta0 = planar_posture(s, sc.arm, s.scenario.x0, "scenario.x0");
  sc.controller = from_root([&] {
    return within("controller",
                  [&] { return control::make_chain_controller(sc.arm, s.controller, s.scenario.x_d, theta_d); });
  });
  sc.x0 = s.scenario.x0;
  sc.t_final = s.scenario.t_final;
  sc.settle_eps = s.scenario.settle_eps;
  sc.options = s.solver;
  return sc;
}

void validate_scenario(const Setup& s) {
  if (uses_planar_arm(s))
    build_chain_scenario(s);
  else
    build_scenario(s);
}

simulation::Outcome simulate(const Setup& s, const StopToken& stop) {
  if (!uses_planar_arm(s)) return simulation::simulate(build_scenario(s), stop);
  const simulation::ChainScenario c = build_chain_scenario(s);
  c.options.validate(c.controller.delay);
  return simulation::ChainSimulator().run(c, stop);
}

control::Controller build_controller(const Setup& s, const model::ArmModel& model) {
  target_angles(s);
  return from_root([&] {
    return within("controller",
                  [&] { return control::make_controller(model, s.controller, s.scenario.x_d, s.scenario.branch); });
  });
}

simulation::Scenario build_scenario(const Setup& s, const model::ArmModel& model) {
  s.validate();
  simulation::Scenario sc;
  sc.model = model;
  sc.controller = build_controller(s, model);
  sc.x0 = s.scenario.x0;
  sc.theta0 = start_angles(s);
  sc.t_final = s.scenario.t_final;
  sc.settle_eps = s.scenario.settle_eps;
  sc.options = s.solver;
  return sc;
}

}  // namespace mskstab::scenario
