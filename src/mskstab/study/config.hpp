#pragma once
// The whole configuration of a run: the scenario setup and the options of the analyses and of the
// design problems, i.e. every section of a configuration file. Its defaults are the paper's
// (configs/paper.toml is the documented form of paper_config(), and a test checks that).
#include "mskstab/basin/convergence.hpp"
#include "mskstab/design/options.hpp"
#include "mskstab/fields.hpp"
#include "mskstab/scenario/setup.hpp"
#include "mskstab/stability/maps.hpp"

namespace mskstab::study {

struct Config {
  scenario::Setup setup;                    // [arm], [muscles], [controller], [scenario], [solver]
  stability::AnalysisOptions analysis;      // [analysis]
  design::TuningOptions design;             // [design]
  design::ForceDesignOptions force_design;  // [force_design]
  basin::BasinOptions basin;                // [basin]

  void validate() const;  // every rule, each message naming its key

  template <class A>
  void describe(A& a) {
    setup.describe(a);
    a.table("analysis", "stability maps, characteristic roots, charts, potential scan",
            [&](auto& t) { analysis.describe(t); });
    a.table("design", "gain tuning (mskstab tune, pareto); FB+FF, Kp = kp I, Kv = kv I, k_e = gamma [1..1]",
            [&](auto& t) { design.describe(t); });
    a.table("force_design", "internal-force design (mskstab design-force): least sum of v_d",
            [&](auto& t) { force_design.describe(t); });
    a.table("basin", "convergence regions of the nonlinear delayed arm by simulation (mskstab basin)",
            [&](auto& t) { basin.describe(t); });
  }
};

inline Config paper_config() { return Config{}; }

}  // namespace mskstab::study
