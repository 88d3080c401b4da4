// A program of another project, built against an installed mskstab (find_package(mskstab)).
#include <cstdio>

#include "mskstab/io/config.hpp"
#include "mskstab/scenario/setup.hpp"
#include "mskstab/stability/analyses.hpp"

int main() {
  using namespace mskstab;
  const io::Config config = io::load_config(std::nullopt, {"controller.delay=0.2"});  // as --set
  const simulation::Outcome run = simulation::simulate(scenario::build_scenario(config.setup));
  const stability::RootsAnalysis roots = stability::roots_analysis(config.setup, config.analysis);
  std::printf("%s, peak tension %.1f N; linearisation %s, %zu stable delay interval(s) up to %.1f s\n",
              to_string(run.status).c_str(), run.peak_tension, to_string(roots.roots.verdict).c_str(),
              roots.margins.stable_intervals.size(), roots.margins.certified_up_to);
}
