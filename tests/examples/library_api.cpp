// The paper's scenario with a longer camera delay: simulated, and its linearisation certified.
#include <cmath>
#include <cstdio>

#include "mskstab/scenario/setup.hpp"
#include "mskstab/stability/roots.hpp"

int main() {
  using namespace mskstab;
  scenario::Setup setup = scenario::paper_setup();                 // Tables I-IV, docs/model.md's corrections
  setup.set_delay(0.5);                                            // T = 0.5 s instead of 0.3 s
  setup.scenario.t_final = 4.0;                                    // and 4 s to settle [s]
  const simulation::Scenario s = scenario::build_scenario(setup);  // validated, typed inputs
  const simulation::Outcome run = simulation::simulate(s);
  const stability::Roots roots = stability::characteristic_roots(stability::linearize(s.model, s.controller));
  std::printf("%s: t_s(1 mm) = %.3f s, peak tension %.1f N; linearisation %s, abscissa %.3f 1/s\n",
              to_string(run.status).c_str(), run.settling_time_1mm.value_or(NAN), run.peak_tension,
              to_string(roots.verdict).c_str(), roots.spectral_abscissa);
}
