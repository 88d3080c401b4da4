// The Python module `mskstab`: thin bindings over the typed library API. Configurations come from
// the io readers (same validation and messages as the command line), analyses are the library's,
// results come back as numpy arrays and dicts (the summaries the io writers store, built in
// memory), and `save(out)` writes the command line's files through the io writers. No numerics
// here: only conversions.
//
// Heavy calls run on a worker thread with the GIL released, each with its own StopSource; the
// calling thread wakes every 50 ms to let Python see Ctrl-C (PyErr_CheckSignals), and on a signal
// asks that call alone to stop at its next safe point, waits for it, and raises KeyboardInterrupt.
#include "common.hpp"

PYBIND11_MODULE(_core, m) {
  using namespace mskstab;
  using namespace mskstab::python;
  m.doc() = R"(mskstab: stability analysis and gain design of a two-link, six-muscle arm under delayed visual
feedback (Matsutani et al.), from Python.

Every function takes a configuration (None: the paper's; a mskstab.Config; a dict; or a TOML file's
path) and "key=value" overrides, validates them as the command line does (bad input raises
mskstab.InputError, a ValueError, with the command line's message), runs one library analysis with
the GIL released (Ctrl-C raises KeyboardInterrupt) and returns a result object: numpy arrays, a
`summary` dict (what the command line writes as JSON; arrays of numbers as numpy arrays, null as
nan) and `save(out)`, which writes the command line's files into the directory `out`.
SI units throughout: m, rad, s, N, kg.

    import mskstab
    run = mskstab.simulate(overrides=["controller.delay=0.2"])
    run.outcome.status, run.outcome.settling_time_1mm   # ('settled', 1.937...)
    run.t, run.x                                        # [s] (n,), [m] (n, 2)
)";
  m.attr("__version__") = io::version();
  py::module_::import("atexit").attr("register")(py::cpp_function(&cancel_calls_at_exit));

  auto input_error = py::register_exception<InputError>(m, "InputError", PyExc_ValueError);
  input_error.attr("__doc__") =
      "Bad input (configuration key, value or rule; unreachable target; ...). The message is the "
      "command line's, without its 'error: ' prefix.";
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const Cancelled&) {  // cancelled by a Ctrl-C (the flag is cleared when the last call ends)
      PyErr_SetNone(PyExc_KeyboardInterrupt);
    }
  });

  m.attr("_cli_path") = MSKSTAB_CLI_PATH;  // this build's command line, for python -m mskstab
  // A result restored from a pickle (mskstab._results.Detached) writes the files its live object wrote
  // when pickled, as save(out) does: staged and committed whole, figures drawn by plots.py `command`.
  m.def(
      "_write_output",
      [](const fs::path& out, const std::map<std::string, py::bytes>& files, const std::string& command, bool figures,
         const std::string& format, int dpi) {
        std::vector<std::pair<fs::path, std::string>> contents;
        for (const auto& [name, bytes] : files) {
          const fs::path rel = fs::path(name).lexically_normal();
          require(rel.is_relative() && !rel.empty() && *rel.begin() != ".." && name.find('\0') == std::string::npos &&
                      rel != fs::path(io::OutputDirectory::kMarker),
                  "Invalid output: file name {} leaves the output directory or is its marker.", name);
          contents.emplace_back(rel, std::string(bytes));
        }
        const io::Figures f = figures_of(figures && !command.empty(), format, dpi);
        save_to(out, [&](const fs::path& d) {
          for (const auto& [rel, text] : contents) {
            io::ensure_directory((d / rel).parent_path());
            io::write_text(d / rel, text);
          }
          if (f.draw) io::plot(command, {d.string()}, f);
        });
      },
      py::arg("out"), py::arg("files"), py::arg("command"), py::arg("figures"), py::arg("format"), py::arg("dpi"));
  bind_config(m);
  bind_model(m);
  bind_simulation(m);
  bind_stability(m);
  bind_basin(m);
  bind_design(m);
  // The 0.1 names of the result classes, for one release (docs/glossary.md).
  m.attr("Roots") = m.attr("RootsAnalysis");
  m.attr("LkMap") = m.attr("LkMapAnalysis");
  m.attr("Charts") = m.attr("ChartAnalysis");
  m.attr("Potential") = m.attr("PotentialAnalysis");
  m.attr("PotentialMap") = m.attr("PotentialMapAnalysis");
  m.attr("Basin") = m.attr("BasinAnalysis");
  m.attr("Tuning") = m.attr("TuneResult");
  m.attr("Pareto") = m.attr("ParetoFront");
  m.attr("ForceDesign") = m.attr("ForceDesignResult");
}
