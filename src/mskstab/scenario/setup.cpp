#include "mskstab/scenario/setup.hpp"

#include <array>

#include "mskstab/error.hpp"

namespace mskstab::scenario {

void Setup::validate() const {
  validate_fields(*this, "");
  arm.validate();
  require(muscles.arrangement != Arrangement::Custom || muscles.custom.size() == 6,
          "Invalid muscles: muscles.arrangement = \"custom\" needs exactly six [[muscles.custom]] entries (found {}).",
          muscles.custom.size());
  solver.validate(controller.delay);
}

Setup paper_setup() { return Setup{}; }

model::ArmModel build_model(const Setup& s) {
  s.validate();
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

simulation::Scenario build_scenario(const Setup& s, const model::ArmModel& model) {
  s.validate();
  simulation::Scenario sc;
  sc.model = model;
  sc.controller = control::make_controller(model, s.controller, s.task.x_d, s.task.branch);
  sc.x0 = s.task.x0;
  sc.theta0 = model::inverse_kinematics(s.arm, s.task.x0, s.task.branch, "scenario.x0");
  sc.t_final = s.task.t_final;
  sc.options = s.solver;
  return sc;
}

}  // namespace mskstab::scenario
