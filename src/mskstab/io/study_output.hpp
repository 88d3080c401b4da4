#pragma once
// Files of the main study: one folder per run, the stability and design folders, outcomes.csv,
// summary.json, the overlay figures and report.md, all from the typed study::PaperStudy.
#include <filesystem>
#include <string>

#include "mskstab/io/output.hpp"
#include "mskstab/study/paper_study.hpp"

namespace mskstab::io {

// Writes everything of the study into dir; `figures` draws the PNGs.
void write_paper_study(const std::filesystem::path& dir, const study::PaperStudy& study, const Figures& figures);

// report.md, rendered from the typed results; `figures` says whether the PNGs exist to link.
std::string study_report(const study::PaperStudy& study, bool figures);

}  // namespace mskstab::io
