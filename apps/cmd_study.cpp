#include <chrono>
#include <memory>

#include <fmt/format.h>

#include "common.hpp"
#include "mskstab/io/paper_study.hpp"

namespace mskstab::app {

void add_study(CLI::App& app) {
  struct Opts {
    ConfigOptions config;
    std::string out = "notebooks_out/paper";
    bool no_figures = false;
  };
  auto o = std::make_shared<Opts>();
  CLI::App* cmd = app.add_subcommand("study", "The main study: the paper's scenario end to end, with report.md");
  o->config.add_to(*cmd);
  cmd->add_option("--out", o->out, "Output directory")->capture_default_str();
  cmd->add_flag("--no-figures", o->no_figures, "Skip the PNG figures");
  cmd->callback([o] {
    const io::Config c = o->config.load();
    const auto start = std::chrono::steady_clock::now();
    io::StudyOptions opts;
    opts.figures = !o->no_figures;
    opts.progress = [](const std::string& line) { fmt::print(stderr, "study: {}\n", line); };
    io::run_paper_study(c, o->out, opts);
    fmt::print(stderr, "study: done in {:.1f} s\n",
               std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
  });
}

}  // namespace mskstab::app
