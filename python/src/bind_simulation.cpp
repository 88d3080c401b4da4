// Python bindings of one simulation (simulation::, mskstab simulate) on any arm.
#include "common.hpp"

namespace mskstab::python {

namespace {

// One run, on the paper's arm or on any other (scenario::uses_planar_arm).
struct PaperRun {
  simulation::Scenario scenario;
  simulation::SimulationResult result;
};
struct ChainRun {
  simulation::ChainScenario scenario;
  simulation::ChainSimulationResult result;
};
struct Simulation {
  io::Config config;
  std::variant<PaperRun, ChainRun> run;
  // f(run) on whichever arm it ran.
  template <class F>
  auto visit(F&& f) const {
    return std::visit(std::forward<F>(f), run);
  }
};
template <class R>
constexpr bool is_chain = std::is_same_v<std::decay_t<R>, ChainRun>;

}  // namespace

void bind_simulation(py::module_& m) {
  // ---- simulate
  py::class_<simulation::Outcome>(m, "Outcome", "The outcome measures of one simulation (summary.json's numbers).")
      .def_property_readonly(
          "status", [](const simulation::Outcome& o) { return to_string(o.status); },
          "'settled' (within scenario.settle_eps of the target from some time on), 'not_settled' or 'diverged'.")
      .def_readonly("reason", &simulation::Outcome::reason, "Why a run diverged; empty otherwise.")
      .def_readonly("settling_time_1mm", &simulation::Outcome::settling_time_1mm,
                    "t_s(1 mm) [s]: the earliest t after which |x - x_d| <= 1 mm; None when not settled.")
      .def_readonly("settling_time_5mm", &simulation::Outcome::settling_time_5mm,
                    "t_s(5 mm) [s]; None when not settled.")
      .def_readonly("settling_time", &simulation::Outcome::settling_time,
                    "t_s(scenario.settle_eps) [s]; None when not settled.")
      .def_readonly("peak_tension", &simulation::Outcome::peak_tension,
                    "Largest applied tension over muscles and time [N].")
      .def_readonly("min_tension", &simulation::Outcome::min_tension, "Smallest applied tension [N].")
      .def_readonly("min_demanded_tension", &simulation::Outcome::min_demanded_tension,
                    "Smallest tension demanded before the clamp [N].")
      .def_readonly("clamp_active_fraction", &simulation::Outcome::clamp_active_fraction,
                    "Share of [0, t_f] with any tension clamp active [1].")
      .def_readonly("final_error", &simulation::Outcome::final_error, "|x(t_end) - x_d| [m].")
      .def_readonly("max_error_last_0_5s", &simulation::Outcome::max_error_last_half_second,
                    "max |x - x_d| over the last 0.5 s [m] (summary.json's max_error_last_0_5s).")
      .def_readonly("max_error_last_half_second", &simulation::Outcome::max_error_last_half_second,
                    "The 0.2 name of max_error_last_0_5s, for one release.")
      .def_readonly("overshoot", &simulation::Outcome::overshoot,
                    "Furthest travel past x_d along the start-target line [m].")
      .def_readonly("path_length", &simulation::Outcome::path_length, "Length of the end-point path [m].")
      .def_readonly("t_end", &simulation::Outcome::t_end, "Where the run ended (t_final unless diverged) [s].")
      .def_property_readonly(
          "accepted_steps", [](const simulation::Outcome& o) { return o.stats.accepted; }, "Accepted solver steps.")
      .def_property_readonly(
          "rejected_steps", [](const simulation::Outcome& o) { return o.stats.rejected; }, "Rejected (dopri5) steps.")
      .def(
          "to_dict", [](const simulation::Outcome& o) { return to_python(io::outcome_json(o)); },
          "The outcome as summary.json writes it.")
      .def("__repr__", [](const simulation::Outcome& o) {
        return fmt::format("mskstab.Outcome({}, t_s(1 mm) = {}, peak tension {:.4g} N, final error {:.3g} m)",
                           to_string(o.status), simulation::format_seconds(o.settling_time_1mm, 4), o.peak_tension,
                           o.final_error);
      });

  py::class_<Simulation>(m, "Simulation", R"(One simulated run: its trajectory sampled every solver.sample [s] from the
dense solution (the rows of trajectory.csv), its outcome, and what produced it.)")
      .def_property_readonly(
          "t",
          [](const Simulation& s) {
            return s.visit(
                [](const auto& r) { return column(r.result.trajectory, [](const auto& p) { return p.t; }); });
          },
          "Sample times, shape (n,) [s].")
      .def_property_readonly(
          "x",
          [](const Simulation& s) {
            return s.visit([](const auto& r) {
              return rows(r.result.trajectory, 2, [](const auto& p, py::ssize_t k) { return p.x[k]; });
            });
          },
          "End point (x, y), shape (n, 2) [m].")
      .def_property_readonly(
          "theta",
          [](const Simulation& s) {
            return s.visit([](const auto& r) {
              if constexpr (is_chain<decltype(r)>)
                return rows(r.result.trajectory, r.scenario.arm.joints(),
                            [](const auto& p, py::ssize_t k) { return p.theta[k]; });
              else
                return rows(r.result.trajectory, 2, [](const auto& p, py::ssize_t k) { return p.y[k]; });
            });
          },
          "Joint angles theta1..n, shape (n_samples, joints) [rad].")
      .def_property_readonly(
          "thetadot",
          [](const Simulation& s) {
            return s.visit([](const auto& r) {
              if constexpr (is_chain<decltype(r)>)
                return rows(r.result.trajectory, r.scenario.arm.joints(),
                            [](const auto& p, py::ssize_t k) { return p.thetadot[k]; });
              else
                return rows(r.result.trajectory, 2, [](const auto& p, py::ssize_t k) { return p.y[2 + k]; });
            });
          },
          "Joint velocities, shape (n_samples, joints) [rad/s].")
      .def_property_readonly(
          "alpha",
          [](const Simulation& s) {
            return s.visit([](const auto& r) {
              py::ssize_t m = 6;
              if constexpr (is_chain<decltype(r)>) m = r.scenario.arm.muscle_count();
              return rows(r.result.trajectory, m, [](const auto& p, py::ssize_t k) { return p.alpha[k]; });
            });
          },
          "Applied muscle tensions alpha1..m (after the clamp), shape (n_samples, muscles) [N].")
      .def_property_readonly(
          "arm",
          [](const Simulation& s) {
            return s.visit([](const auto& r) -> std::string {
              if constexpr (is_chain<decltype(r)>)
                return r.scenario.arm.name;
              else
                return "paper";
            });
          },
          "The arm's name: 'paper' (the paper's arm, its closed forms), a preset's, or an imported model's.")
      .def_property_readonly(
          "outcome", [](const Simulation& s) { return s.visit([](const auto& r) { return r.result.outcome; }); },
          "The outcome measures (mskstab.Outcome).")
      .def_property_readonly(
          "controller",
          [](const Simulation& s) {
            return s.visit([](const auto& r) { return std::string(to_string(r.scenario.controller.kind)); });
          },
          "'fbff', 'ff' or 'fb'.")
      .def_property_readonly(
          "x_d",
          [](const Simulation& s) {
            return s.visit([](const auto& r) { return to_python(io::matrix(r.scenario.controller.x_d)); });
          },
          "Target end point, shape (2,) [m].")
      .def_property_readonly(
          "v_d",
          [](const Simulation& s) {
            return s.visit([](const auto& r) { return to_python(io::matrix(r.scenario.controller.v_d)); });
          },
          "Feedforward internal force, shape (muscles,) [N] (zero for FB).")
      .def_readonly("config", &Simulation::config, "The configuration of the run (mskstab.Config).")
      .def_property_readonly(
          "summary",
          [](const Simulation& s) {
            return s.visit([&](const auto& r) {
              if constexpr (is_chain<decltype(r)>)
                return to_python(io::chain_simulation_summary(s.config, r.scenario, r.result.outcome));
              else
                return to_python(io::simulation_summary(s.config, r.scenario, r.result.outcome));
            });
          },
          "summary.json as a dict (outcome, x0, x_d, v_d, config; on another arm also its name, theta0, theta_d).")
      .def(
          "save",
          [](const Simulation& s, const fs::path& out, bool figures, const std::string& format, int dpi) {
            save_to(out, [&](const fs::path& d) {
              s.visit([&](const auto& r) {
                if constexpr (is_chain<decltype(r)>)
                  io::write_chain_simulation(d, s.config, r.scenario, r.result, figures_of(figures, format, dpi));
                else
                  io::write_simulation(d, s.config, r.scenario, r.result, figures_of(figures, format, dpi));
              });
            });
          },
          py::arg("out"), py::arg("figures") = false, py::arg("format") = "png", py::arg("dpi") = 130,
          "Writes trajectory.csv, summary.json (and with figures=True the PNGs) into the directory `out`, as "
          "`mskstab simulate --out` does (whole or not at all).");

  m.def(
      "simulate",
      [](const py::object& config, const std::vector<std::string>& overrides,
         const std::optional<std::string>& controller, std::optional<double> sample) {
        io::Config c = make_config(config, overrides);
        io::apply_command_options(c, {.controller = controller, .sample = sample}, "");
        return run_released([c](const StopToken& stop) {
          if (scenario::uses_planar_arm(c.setup)) {
            simulation::ChainScenario s = scenario::build_chain_scenario(c.setup);
            simulation::ChainSimulationResult r = simulation::simulate_chain(s, stop);
            return Simulation{c, ChainRun{std::move(s), std::move(r)}};
          }
          simulation::Scenario s = scenario::build_scenario(c.setup);
          simulation::SimulationResult r = simulation::simulate_sampled(s, stop);
          return Simulation{c, PaperRun{std::move(s), std::move(r)}};
        });
      },
      py::arg("config") = py::none(), py::arg("overrides") = std::vector<std::string>{}, py::kw_only(),
      py::arg("controller") = py::none(), py::arg("sample") = py::none(),
      (std::string(R"(Simulates the delayed closed loop (mskstab simulate).

    controller: 'fbff' (feedback + feedforward), 'ff' or 'fb'; default: controller.kind.
    sample: sampling interval of the returned trajectory [s]; default: solver.sample (0.01 s).)") +
       kConfigArgs + R"(

Returns a mskstab.Simulation: t (n,) [s], x (n, 2) [m], theta (n, joints) [rad], thetadot (n, joints)
[rad/s], alpha (n, muscles) [N], outcome (status, settling_time_1mm [s], peak_tension [N], final_error
[m], ...), arm, summary (summary.json as a dict), save(out). Any arm: on the paper's, joints = 2 and
muscles = 6. An unstable run is a result (status 'diverged'), not an
error; bad input raises mskstab.InputError. Releases the GIL; Ctrl-C raises KeyboardInterrupt.

    run = mskstab.simulate(overrides=["controller.delay=0.5"], controller="fbff")
    plt.plot(run.t, run.x[:, 0]))")
          .c_str());
}

}  // namespace mskstab::python
