#pragma once
// The main study: the paper's scenario end to end (Tables I-V), into one folder with a report.
#include <filesystem>
#include <functional>
#include <string>

#include "mskstab/io/config.hpp"

namespace mskstab::io {

struct StudyOptions {
  bool figures = true;
  std::function<void(const std::string&)> progress;  // one line per finished piece of work
};

// Runs FB+FF, FF and FB at the Table IV gains and the reconstructed Table V high-gain set on top
// of `base`, writing <dir>/<run>/{trajectory.csv, summary.json, figures}, <dir>/outcomes.csv,
// <dir>/summary.json, the overlay figures and <dir>/report.md.
void run_paper_study(const Config& base, const std::filesystem::path& dir, const StudyOptions& options);

}  // namespace mskstab::io
