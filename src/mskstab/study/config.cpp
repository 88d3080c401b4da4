#include "mskstab/study/config.hpp"

namespace mskstab::study {

void Config::validate() const {
  setup.validate();
  within("analysis", [&] { analysis.validate(); });
  within("design", [&] { design.validate(); });
  within("force_design", [&] { force_design.validate(); });
  within("basin", [&] { basin.validate(); });
  // The grids the commands would build, in cells and memory, here and not when their work reaches
  // them (issue 25: a basin gain map's spacing was refused after the whole delay sweep, naming
  // basin.min_spacing; grids under the cell limit but over the memory died with bad_alloc).
  // The disc the arm's end point reaches. An MJCF arm not read yet is checked when it is
  // (io::load_config validates again after reading it).
  if (!setup.arm_mjcf.empty() && !setup.imported_arm) return;
  const double arm = scenario::uses_planar_arm(setup) ? stability::chain_reach(scenario::build_planar_arm(setup)).max
                                                      : setup.arm.L1 + setup.arm.L2;
  within("analysis", [&] {
    stability::require_grid(arm, analysis.grid_spacing, "grid_spacing", stability::kLkMapBytesPerCell);
    stability::require_grid(arm, analysis.target_grid_spacing, "target_grid_spacing");
  });
  const double kept = stability::kKeptMapBytesPerCell;  // each map of the delay sweep and its bisection is kept
  within("basin", [&] {
    stability::require_grid(arm, basin.min_spacing, "min_spacing",
                            stability::kConvergenceMapBytesPerCell + kept * basin.kept_maps());
    if (basin.gain_points > 0)
      stability::require_grid(arm, basin.gain_grid_spacing, "gain_grid_spacing",
                              stability::kConvergenceMapBytesPerCell + kept);
  });
}

}  // namespace mskstab::study
