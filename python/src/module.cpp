// The Python module `mskstab`: thin bindings over the typed library API. Configurations come from
// the io readers (same validation and messages as the command line), analyses are the library's,
// results come back as numpy arrays and dicts (the summaries the io writers store, built in
// memory), and `save(out)` writes the command line's files through the io writers. No numerics
// here: only conversions.
//
// Heavy calls run on a worker thread with the GIL released, each with its own StopSource; the
// calling thread wakes every 50 ms to let Python see Ctrl-C (PyErr_CheckSignals), and on a signal
// asks that call alone to stop at its next safe point, waits for it, and raises KeyboardInterrupt.
#include <algorithm>
#include <atomic>
#include <chrono>
#include <complex>
#include <condition_variable>
#include <filesystem>
#include <future>
#include <mutex>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <tuple>
#include <type_traits>
#include <variant>
#include <vector>

#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>
#include <toml++/toml.h>

#include "mskstab/basin/convergence.hpp"
#include "mskstab/design/force_design.hpp"
#include "mskstab/design/pareto.hpp"
#include "mskstab/design/tuning.hpp"
#include "mskstab/error.hpp"
#include "mskstab/io/basin_output.hpp"
#include "mskstab/io/config.hpp"
#include "mskstab/io/design_output.hpp"
#include "mskstab/io/inspect.hpp"
#include "mskstab/io/output.hpp"
#include "mskstab/io/simulation_output.hpp"
#include "mskstab/io/stability_output.hpp"
#include "mskstab/scenario/setup.hpp"
#include "mskstab/stability/analyses.hpp"
#include "mskstab/stop.hpp"

namespace py = pybind11;
using namespace py::literals;
using namespace mskstab;
namespace fs = std::filesystem;

namespace {

// ---- running heavy calls ----------------------------------------------------------------------

// Heavy calls in flight, across Python threads, by their stop sources: a Ctrl-C stops the call it
// interrupts; the interpreter's exit stops them all (cancel_calls_at_exit).
std::mutex g_calls_mutex;
std::condition_variable g_calls_done;
std::vector<const StopSource*> g_calls;
// Set when the interpreter exits (cancel_calls_at_exit): a call that ends after that, cancelled in a
// daemon thread, does not return into the interpreter that is being finalised.
std::atomic<bool> g_exiting{false};
struct InFlight {
  explicit InFlight(const StopSource& s) : source(&s) {
    std::lock_guard<std::mutex> lock(g_calls_mutex);
    g_calls.push_back(source);
  }
  ~InFlight() {
    std::lock_guard<std::mutex> lock(g_calls_mutex);
    g_calls.erase(std::find(g_calls.begin(), g_calls.end(), source));
    g_calls_done.notify_all();
  }
  InFlight(const InFlight&) = delete;
  InFlight& operator=(const InFlight&) = delete;
  const StopSource* source;
};

// Runs f(stop) on a worker thread without the GIL; Ctrl-C in the calling thread stops it.
template <class F>
auto run_released(F&& f) -> decltype(f(std::declval<const StopToken&>())) {
  const StopSource stop;
  std::optional<InFlight> in_flight(std::in_place, stop);
  auto done = std::async(std::launch::async, [&f, token = stop.token()] { return f(token); });
  for (;;) {
    {
      py::gil_scoped_release release;
      if (done.wait_for(std::chrono::milliseconds(50)) == std::future_status::ready) {
        if (!g_exiting) break;
        // The interpreter is exiting and this thread (a daemon's) is still in a call, cancelled by
        // cancel_calls_at_exit: its KeyboardInterrupt would be printed as a traceback cut off by the
        // exit. The call is over; the thread waits, without the GIL, for the process to end, as
        // Python's own daemon threads do when they reach a finalising interpreter.
        in_flight.reset();
        for (;;) std::this_thread::sleep_for(std::chrono::hours(1));
      }
    }
    if (PyErr_CheckSignals() != 0) {  // a Python signal handler raised (KeyboardInterrupt)
      stop.request_stop();
      {
        py::gil_scoped_release release;
        done.wait();  // the work stops at its next safe point; its result or Cancelled is dropped
      }
      throw py::error_already_set();
    }
  }
  return done.get();
}

// At interpreter exit: cancel the calls still in flight (daemon threads) and wait for them, so that
// no worker outlives the interpreter.
void cancel_calls_at_exit() {
  py::gil_scoped_release release;
  std::unique_lock<std::mutex> lock(g_calls_mutex);
  if (g_calls.empty()) return;
  g_exiting = true;
  for (const StopSource* s : g_calls) s->request_stop();
  g_calls_done.wait_for(lock, std::chrono::seconds(10), [] { return g_calls.empty(); });
}

// A Python value becomes TOML nested at most as deep as a configuration file may be (the keys and
// list elements on its path, dotted keys counted by their parts): a self-containing list or dict
// would recurse without end, and a deep one would reach the tables' recursion.
constexpr int kMaxDepth = io::kMaxNesting;

// ---- JSON -> Python -----------------------------------------------------------------------------

// The shape of a JSON array of numbers (nested, rectangular; null counts as a number: NaN), or empty.
std::optional<std::vector<py::ssize_t>> numeric_shape(const nlohmann::json& j) {
  if (j.is_number() || j.is_null()) return std::vector<py::ssize_t>{};
  if (!j.is_array() || j.empty()) return std::nullopt;
  auto first = numeric_shape(j[0]);
  if (!first) return std::nullopt;
  for (std::size_t i = 1; i < j.size(); ++i)
    if (numeric_shape(j[i]) != first) return std::nullopt;
  first->insert(first->begin(), static_cast<py::ssize_t>(j.size()));
  return first;
}
void flatten(const nlohmann::json& j, double*& out) {
  if (j.is_array()) {
    for (const auto& e : j) flatten(e, out);
    return;
  }
  *out++ = j.is_null() ? std::nan("") : j.get<double>();
}

// JSON as Python objects; with `arrays`, arrays of numbers become float numpy arrays (null -> nan).
py::object to_python(const nlohmann::json& j, bool arrays = true) {
  switch (j.type()) {
    case nlohmann::json::value_t::null:
      return py::none();
    case nlohmann::json::value_t::boolean:
      return py::bool_(j.get<bool>());
    case nlohmann::json::value_t::number_integer:
      return py::int_(j.get<std::int64_t>());
    case nlohmann::json::value_t::number_unsigned:
      return py::int_(j.get<std::uint64_t>());
    case nlohmann::json::value_t::number_float:
      return py::float_(j.get<double>());
    case nlohmann::json::value_t::string:
      return py::str(j.get<std::string>());
    case nlohmann::json::value_t::object: {
      py::dict d;
      for (auto it = j.begin(); it != j.end(); ++it) d[py::str(it.key())] = to_python(it.value(), arrays);
      return d;
    }
    case nlohmann::json::value_t::array: {
      if (arrays) {
        if (const auto shape = numeric_shape(j); shape && !shape->empty()) {
          py::array_t<double> a(*shape);
          double* out = a.mutable_data();
          flatten(j, out);
          return a;
        }
      }
      py::list l;
      for (const auto& e : j) l.append(to_python(e, arrays));
      return l;
    }
    default:
      return py::none();
  }
}

// ---- numpy arrays from library results -----------------------------------------------------------

template <class T>
py::array_t<T> array1(const std::vector<T>& v) {
  py::array_t<T> a(static_cast<py::ssize_t>(v.size()));
  std::copy(v.begin(), v.end(), a.mutable_data());
  return a;
}
// n x cols from a per-element getter writing `cols` values.
template <class Seq, class Get>
py::array_t<double> rows(const Seq& seq, py::ssize_t cols, Get get) {
  py::array_t<double> a({static_cast<py::ssize_t>(seq.size()), cols});
  auto m = a.mutable_unchecked<2>();
  for (py::ssize_t i = 0; i < static_cast<py::ssize_t>(seq.size()); ++i)
    for (py::ssize_t k = 0; k < cols; ++k) m(i, k) = get(seq[static_cast<std::size_t>(i)], k);
  return a;
}
template <class Seq, class Get>
py::array_t<double> column(const Seq& seq, Get get) {
  py::array_t<double> a(static_cast<py::ssize_t>(seq.size()));
  double* out = a.mutable_data();
  for (const auto& e : seq) *out++ = static_cast<double>(get(e));
  return a;
}
template <class Seq, class Get>
py::array_t<bool> flags(const Seq& seq, Get get) {
  py::array_t<bool> a(static_cast<py::ssize_t>(seq.size()));
  bool* out = a.mutable_data();
  for (const auto& e : seq) *out++ = static_cast<bool>(get(e));
  return a;
}
// A grid stored x fastest, as an (ny, nx) array.
template <class T, class V>
py::array_t<T> grid(const std::vector<V>& v, std::size_t nx, std::size_t ny) {
  if (v.size() != nx * ny) throw std::logic_error("mskstab: a grid's values do not match its axes");
  py::array_t<T> a({static_cast<py::ssize_t>(ny), static_cast<py::ssize_t>(nx)});
  T* out = a.mutable_data();
  for (std::size_t k = 0; k < nx * ny; ++k) out[k] = static_cast<T>(v[k]);
  return a;
}
double value_or_nan(const std::optional<double>& v) { return v ? *v : std::nan(""); }
double verdict_value(stability::Verdict v) {
  return v == stability::Verdict::Stable ? 1.0 : v == stability::Verdict::Unstable ? 0.0 : std::nan("");
}

// ---- configurations ---------------------------------------------------------------------------

// A Python str as UTF-8; a str that has none (a lone surrogate such as '\ud800') is bad input.
std::string utf8(py::handle s, const std::string& key) {
  Py_ssize_t size = 0;
  const char* data = PyUnicode_AsUTF8AndSize(s.ptr(), &size);
  if (!data) {
    PyErr_Clear();
    throw InputError(
        fmt::format("Invalid configuration: {} = {}; it is not valid text (a lone surrogate has no UTF-8 "
                    "form).",
                    printable(key), printable(py::str(py::repr(s)).cast<std::string>())));
  }
  return std::string(data, static_cast<std::size_t>(size));
}

// Appends the TOML value of a Python value to `out` (for a configuration given as a dict): dicts
// are tables, lists and tuples arrays, bool, int, float and str their TOML kinds; numpy arrays and
// scalars through tolist(). Keys with dots are paths ({"controller.delay": 0.2}).
// `depth`: of the node the value is (a dict's keys lie below it, a list's elements one deeper).
void fill_table(toml::table& t, const py::dict& d, const std::string& prefix, int depth = 0);
void push_value(toml::array& out, py::handle v, const std::string& key, int depth, bool listed = false) {
  require(depth <= kMaxDepth, "Invalid configuration: {}; the value is nested deeper than {} levels (nesting limit).",
          printable(key), kMaxDepth);
  if (py::isinstance<py::bool_>(v)) return void(out.push_back(v.cast<bool>()));
  if (py::isinstance<py::dict>(v)) {
    toml::table t;
    fill_table(t, py::reinterpret_borrow<py::dict>(v), key, depth);
    return void(out.push_back(std::move(t)));
  }
  if (py::isinstance<py::str>(v)) return void(out.push_back(utf8(v, key)));
  if (py::isinstance<py::float_>(v)) return void(out.push_back(v.cast<double>()));
  if (!listed && py::hasattr(v, "tolist")) return push_value(out, v.attr("tolist")(), key, depth, true);  // numpy
  if (py::isinstance<py::list>(v) || py::isinstance<py::tuple>(v)) {
    toml::array a;
    for (py::handle e : v) push_value(a, e, key, depth + 1);
    return void(out.push_back(std::move(a)));
  }
  if (py::isinstance<py::int_>(v)) {
    try {
      return void(out.push_back(v.cast<std::int64_t>()));
    } catch (const py::cast_error&) {  // beyond TOML's 64-bit integers: the number it is, if a double holds it
      const double d = PyFloat_AsDouble(v.ptr());
      if (!(d == -1.0 && PyErr_Occurred())) return void(out.push_back(d));
      PyErr_Clear();
    }
  }
  throw InputError(
      fmt::format("Invalid configuration: {} = {}; it must be a number, a string, true or false, a list or a dict.",
                  key, printable(py::str(py::repr(v)).cast<std::string>())));
}
void fill_table(toml::table& t, const py::dict& d, const std::string& prefix, int depth) {
  for (auto [k, v] : d) {
    if (!py::isinstance<py::str>(k))
      throw InputError(fmt::format("Invalid configuration: key {} in {}; keys must be strings.",
                                   printable(py::str(py::repr(k)).cast<std::string>()),
                                   prefix.empty() ? "the dict" : prefix));
    const std::string name = utf8(k, prefix.empty() ? "a key" : "a key in " + prefix);
    const int parts = static_cast<int>(std::count(name.begin(), name.end(), '.')) + 1;
    require(depth + parts <= kMaxDepth,
            "Invalid configuration: {}; the key is nested deeper than {} levels (nesting limit).",
            printable(join_key(prefix, name)), kMaxDepth);
    toml::table* at = &t;
    std::size_t start = 0;
    for (std::size_t dot; (dot = name.find('.', start)) != std::string::npos; start = dot + 1) {
      const std::string part = name.substr(start, dot - start);
      toml::node* next = at->get(part);
      if (!next) next = &at->insert(part, toml::table{}).first->second;
      if (!next->is_table())
        throw InputError(fmt::format("Invalid configuration: {}; {} is not a table.", printable(join_key(prefix, name)),
                                     printable(join_key(prefix, name.substr(0, dot)))));
      at = next->as_table();
    }
    toml::array one;
    push_value(one, v, join_key(prefix, name), depth + parts);
    at->insert_or_assign(name.substr(start), *one.get(0));
  }
}

std::string dict_to_toml(const py::dict& d) {
  toml::table t;
  fill_table(t, d, "");
  std::ostringstream os;
  os << t;
  return os.str();
}

// An old key read under its new name (io::renamed_keys): a FutureWarning, shown by default.
void warn_renamed(const std::string& text) {
  if (PyErr_WarnEx(PyExc_FutureWarning, text.c_str(), 1) != 0) throw py::error_already_set();
}

// A configuration from what the caller gave: None (the paper's), a Config, a dict, or a path to a
// TOML file; then the `key=value` overrides, as `--set` applies them.
io::Config make_config(const py::object& source, const std::vector<std::string>& overrides) {
  if (source.is_none()) return io::load_config(std::nullopt, overrides, warn_renamed);
  if (py::isinstance<io::Config>(source)) {
    const auto& c = source.cast<const io::Config&>();
    return overrides.empty() ? c
                             : io::config_from_toml_string(io::to_toml_string(c), overrides, "<Config>", warn_renamed);
  }
  if (py::isinstance<py::dict>(source))
    return io::config_from_toml_string(dict_to_toml(py::reinterpret_borrow<py::dict>(source)), overrides, "<dict>",
                                       warn_renamed);
  if (py::isinstance<py::str>(source) || py::hasattr(source, "__fspath__"))
    return io::load_config(fs::path(py::module_::import("os").attr("fspath")(source).cast<std::string>()), overrides,
                           warn_renamed);
  throw py::type_error("config must be None, a mskstab.Config, a dict, or a path to a TOML file");
}

template <class E>
void set_enum(E& field, const std::optional<std::string>& name, const char* key) {
  if (name) field = parse_enum<E>(*name, key);
}

// Figures drawn (or not) by this build's scripts/plots.py, as the command line draws them.
io::Figures figures_of(bool draw) {
  io::Figures f(draw);
  f.plot_dir = MSKSTAB_PLOT_DIR;
  f.python = MSKSTAB_PYTHON;
  return f;
}

// Writes into the output directory `out` as the command line does: staged, committed whole.
template <class W>
void save_to(const fs::path& out, W&& write) {
  py::gil_scoped_release release;
  io::OutputDirectory dir(out);
  write(dir.path());
  dir.commit();
}

// ---- results ----------------------------------------------------------------------------------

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
struct RootsResult {
  io::Config config;
  stability::RootsAnalysis a;
};
struct LkMapResult {
  io::Config config;
  stability::LkMapAnalysis a;
};
struct ChartResult {
  io::Config config;
  stability::ChartAnalysis a;
};
struct PotentialResult {
  io::Config config;
  stability::PotentialAnalysis a;
};
struct PotentialMapResult {
  io::Config config;
  stability::PotentialMapAnalysis a;
};
struct BasinResult {
  io::Config config;
  basin::BasinAnalysis a;
};
struct TuneResult {
  io::Config config;
  design::TuneResult r;
};
struct ParetoResult {
  io::Config config;
  design::ParetoFront f;
};
struct ForceDesignResult {
  io::Config config;
  design::ForceDesignResult r;
};

// The sweep options of a call; its stop is added by run_released's worker (with_stop).
sweep::SweepOptions sweep_options(long long threads, bool progress) {
  require(threads >= 0 && threads <= sweep::SweepOptions::kMaxThreads,
          "Invalid option: threads = {}; it must lie in [0, {}] (0 = all cores).", threads,
          sweep::SweepOptions::kMaxThreads);
  sweep::SweepOptions s;
  s.threads = static_cast<unsigned>(threads);
  s.progress = progress;
  s.validate();
  return s;
}
sweep::SweepOptions with_stop(sweep::SweepOptions s, const StopToken& stop) {
  s.context.stop = stop;
  return s;
}

py::dict chart_dict(const stability::Chart& c, const char* x, const char* y) {
  const std::size_t nx = c.xs.size(), ny = c.ys.size();
  std::vector<double> stable(c.verdict.size());
  std::transform(c.verdict.begin(), c.verdict.end(), stable.begin(), verdict_value);
  auto d = py::dict(py::arg(x) = array1(c.xs), py::arg(y) = array1(c.ys),
                    "spectral_abscissa"_a = grid<double>(c.spectral_abscissa, nx, ny),
                    "stable"_a = grid<double>(stable, nx, ny),
                    "collocation_points"_a = grid<int>(c.collocation_points, nx, ny));
  // No LK columns on an arm of n != 2 joints ((26)-(27) are derived for two).
  if (!c.lk_target.empty()) d["lk_target"] = grid<bool>(c.lk_target, nx, ny);
  if (!c.lk_workspace.empty()) d["lk_workspace"] = grid<bool>(c.lk_workspace, nx, ny);  // gain charts only
  return d;
}

py::dict basin_map_dict(const basin::Map& m) {
  py::list status, convergence, why, evidence;
  for (const auto& c : m.cells) {
    status.append(c.status_known ? std::string(to_string(c.status)) : std::string("not inferred"));
    convergence.append(to_string(c.convergence));
    why.append(c.simulated ? std::string(to_string(c.why)) : std::string("not simulated"));
    evidence.append(to_string(c.evidence));
  }
  const py::object array = py::module_::import("numpy").attr("array");
  return py::dict(
      "delay"_a = m.delay, "fixed_end"_a = to_python(io::matrix(m.fixed_end)), "spacing"_a = m.spacing,
      "x"_a = rows(m.cells, 2, [](const basin::Cell& c, py::ssize_t k) { return c.x[k]; }),
      "convergence"_a = array(convergence), "why_not_converged"_a = array(why), "evidence"_a = array(evidence),
      "status_at_t_final"_a = array(status),
      "simulated"_a = flags(m.cells, [](const basin::Cell& c) { return c.simulated; }),
      "horizon"_a = column(m.cells, [](const basin::Cell& c) { return c.simulated ? c.horizon : std::nan(""); }),
      "settling_time"_a = column(m.cells, [](const basin::Cell& c) { return value_or_nan(c.settling_time); }),
      "settling_time_1mm"_a = column(m.cells, [](const basin::Cell& c) { return value_or_nan(c.settling_time_1mm); }),
      "settling_time_5mm"_a = column(m.cells, [](const basin::Cell& c) { return value_or_nan(c.settling_time_5mm); }),
      "peak_tension"_a = column(m.cells, [](const basin::Cell& c) { return c.peak_tension; }),
      "final_error"_a = column(m.cells, [](const basin::Cell& c) { return c.final_error; }),
      "lk"_a = flags(m.cells, [](const basin::Cell& c) { return c.lk; }),
      "all_converge_radius"_a = m.all_converge_radius, "all_settled_radius"_a = m.all_settled_radius);
}

constexpr const char* kConfigArgs = R"(
    config: None (the paper's configuration), a mskstab.Config, a dict ({"controller": {"delay": 0.2}}
        or {"controller.delay": 0.2}), or the path of a TOML file (as configs/paper.toml).
    overrides: "key=value" strings applied in order, as the command line's --set.)";

}  // namespace

PYBIND11_MODULE(mskstab, m) {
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

  // ---- Config
  py::class_<io::Config>(m, "Config", R"(The whole configuration of a run: every section of a configuration file
([arm], [muscles], [controller], [scenario], [solver], [analysis], [design], [basin]), validated.
configs/paper.toml documents every key with its meaning, unit and rule (Config().documented_toml()).)")
      .def(py::init([](const py::object& source, const std::vector<std::string>& overrides) {
             return make_config(source, overrides);
           }),
           py::arg("config") = py::none(), py::arg("overrides") = std::vector<std::string>{},
           (std::string("A validated configuration.\n") + kConfigArgs +
            "\n\nRaises mskstab.InputError naming the key, the value and the rule.")
               .c_str())
      .def_static(
          "from_file",
          [](const fs::path& path, const std::vector<std::string>& overrides) {
            return io::load_config(path, overrides, warn_renamed);
          },
          py::arg("path"), py::arg("overrides") = std::vector<std::string>{},
          "The configuration of a TOML file (as mskstab --config FILE --set ...).")
      .def_static(
          "from_toml",
          [](const std::string& text, const std::vector<std::string>& overrides) {
            return io::config_from_toml_string(text, overrides, "<string>", warn_renamed);
          },
          py::arg("text"), py::arg("overrides") = std::vector<std::string>{},
          "The configuration of a TOML document given as a string.")
      .def_static(
          "from_dict",
          [](const py::dict& d, const std::vector<std::string>& overrides) { return make_config(d, overrides); },
          py::arg("d"), py::arg("overrides") = std::vector<std::string>{},
          "The configuration of a dict of sections ({'controller': {'delay': 0.2}}; dotted keys are paths). "
          "Missing keys keep the paper's values.")
      .def(
          "with_overrides",
          [](const io::Config& c, const std::vector<std::string>& overrides) {
            return io::config_from_toml_string(io::to_toml_string(c), overrides, "<Config>", warn_renamed);
          },
          py::arg("overrides"), "A copy with the 'key=value' overrides applied (as --set), validated.")
      .def("to_toml", &io::to_toml_string, "Every key as TOML (reads back to an equal Config).")
      .def("documented_toml", &io::documented_toml,
           "Every key as TOML with its meaning, unit and rule (what `mskstab config` prints).")
      .def(
          "to_dict", [](const io::Config& c) { return to_python(io::to_json(c), false); },
          "Every key as a dict of sections (plain lists; what summary.json records as 'config').")
      .def(
          "__eq__",
          [](const io::Config& a, const py::object& b) -> py::object {
            if (!py::isinstance<io::Config>(b)) return py::reinterpret_borrow<py::object>(Py_NotImplemented);
            return py::bool_(io::to_toml_string(a) == io::to_toml_string(b.cast<const io::Config&>()));
          },
          py::is_operator(), "Equal when every key is equal.")
      .def(py::pickle(
          [](const io::Config& c) { return io::to_toml_string(c); },
          [](const std::string& text) { return io::config_from_toml_string(text, {}, "<pickle>", warn_renamed); }))
      .def("__copy__", [](const io::Config& c) { return c; })
      .def(
          "__deepcopy__", [](const io::Config& c, const py::object&) { return c; }, py::arg("memo"))
      .def("__repr__", [](const io::Config& c) {
        return fmt::format("mskstab.Config(controller={}, delay={} s, x0={}, x_d={})",
                           to_string(c.setup.controller.kind), c.setup.controller.delay,
                           io::matrix(c.setup.scenario.x0).dump(), io::matrix(c.setup.scenario.x_d).dump());
      });

  m.def(
      "paper_config", [] { return io::paper_config(); },
      "The paper's configuration (Tables I-IV with the specification's corrections; configs/paper.toml).");

  // ---- inspect
  m.def(
      "inspect",
      [](const py::object& config, const std::vector<std::string>& overrides, std::optional<Vec2> theta,
         std::optional<Vec2> x) {
        const io::Config c = make_config(config, overrides);
        if (theta && x) throw InputError("Invalid option: give theta or x, not both.");
        for (const auto& [name, v, unit] : {std::tuple{"theta", theta, "rad"}, std::tuple{"x", x, "m"}})
          require(!v || v->allFinite(), "Invalid option: {} = [{}, {}]; it must be two finite numbers ({}).", name,
                  v ? (*v)[0] : 0.0, v ? (*v)[1] : 0.0, unit);
        if (scenario::uses_planar_arm(c.setup)) {
          require(!theta && !x,
                  "Invalid option: theta and x are for the paper's arm; on another arm ({}) inspect looks at the "
                  "configured target scenario.x_d.",
                  scenario::arm_key(c.setup));
          return to_python(io::inspect_planar_json(c.setup));
        }
        if (x) theta = model::inverse_kinematics(c.setup.arm, *x, c.setup.scenario.branch, "x");
        return to_python(io::inspect_json(c.setup, theta));
      },
      py::arg("config") = py::none(), py::arg("overrides") = std::vector<std::string>{}, py::kw_only(),
      py::arg("theta") = py::none(), py::arg("x") = py::none(),
      (std::string(R"(The model at the configured target (or at joint angles `theta` [rad], or end point `x` [m] on the
configured branch), as `mskstab inspect` prints it. Returns a dict of numpy arrays:
theta_d (2,) [rad], x_d (2,) [m], J (2,2) [m], W (2,6) [m], Jhat (6,2) [1], q_d (6,) [m], k_e (6,) [N],
v_d (6,) [N], M (2,2) [kg m^2], K_ff (2,2) [N m/rad], K_ff_eigenvalues (2,) [N m/rad], and
v_d_positive, W_singular_value_ratio, arrangement, gains, units. FB has no feedforward: k_e = v_d = 0.
On another arm (arm.preset, arm.mjcf, [[arm.links]]) at the configured target only: arm (name, joints,
muscles), theta_d (n,), J (2, n), W (n, m), q_d, k_e, v_d (m,), M, K_ff (n, n), K_ff_eigenvalues, and
for n > 2 K_ff_null_space_eigenvalues.
)") + kConfigArgs)
          .c_str());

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
      .def_readonly("max_error_last_half_second", &simulation::Outcome::max_error_last_half_second,
                    "max |x - x_d| over the last 0.5 s [m].")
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
          [](const Simulation& s, const fs::path& out, bool figures) {
            save_to(out, [&](const fs::path& d) {
              s.visit([&](const auto& r) {
                if constexpr (is_chain<decltype(r)>)
                  io::write_chain_simulation(d, s.config, r.scenario, r.result, figures_of(figures));
                else
                  io::write_simulation(d, s.config, r.scenario, r.result, figures_of(figures));
              });
            });
          },
          py::arg("out"), py::arg("figures") = false,
          "Writes trajectory.csv, summary.json (and with figures=True the PNGs) into the directory `out`, as "
          "`mskstab simulate --out` does (whole or not at all).");

  m.def(
      "simulate",
      [](const py::object& config, const std::vector<std::string>& overrides,
         const std::optional<std::string>& controller, std::optional<double> sample) {
        io::Config c = make_config(config, overrides);
        set_enum(c.setup.controller.kind, controller, "controller");
        if (sample) c.setup.solver.sample = *sample;
        c.validate();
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

  // ---- roots
  py::class_<RootsResult>(m, "RootsAnalysis",
                          "Certified characteristic roots and delay margins of the linearisation at the target.")
      .def_property_readonly(
          "verdict", [](const RootsResult& r) { return to_string(r.a.roots.verdict); },
          "'stable', 'unstable' or 'undecided' (a budget ran out; see summary['limited_by']); summary['verdict_from'] "
          "says whether the root search or the delay scan decided.")
      .def_property_readonly(
          "spectral_abscissa", [](const RootsResult& r) { return r.a.roots.spectral_abscissa; },
          "max Re s over the roots found [1/s]; exact when complete.")
      .def_property_readonly(
          "roots", [](const RootsResult& r) { return array1(r.a.roots.roots); },
          "Rightmost roots, complex, shape (count,) [1/s] (conjugates both listed).")
      .def_property_readonly(
          "residuals", [](const RootsResult& r) { return array1(r.a.roots.residuals); },
          "Relative residual of each root [1].")
      .def_property_readonly(
          "complete", [](const RootsResult& r) { return r.a.roots.complete; },
          "Every root in the certified region was found.")
      .def_property_readonly(
          "unstable_count", [](const RootsResult& r) { return r.a.roots.unstable_count; },
          "Roots with Re s > 0 (with multiplicity); None when not known (search incomplete, or a root too close to the "
          "axis to place).")
      .def_property_readonly(
          "unstable_count_at_least", [](const RootsResult& r) { return r.a.roots.unstable_count_at_least; },
          "Roots found with Re s > 0, each verified, with multiplicity: a proven lower bound, complete or not.")
      .def_property_readonly(
          "roots_status",
          [](const RootsResult& r) { return io::roots_json(r.a)["roots_status"].get<std::vector<std::string>>(); },
          "Per listed root: 'certified' (every root right of it was found: the true rightmost) or 'found, not "
          "certified complete'.")
      .def_property_readonly(
          "delay_margin", [](const RootsResult& r) { return r.a.margins.delay_margin; },
          "First delay at which stability is lost [s], only when proven (0: unstable without delay); None when "
          "stable up to analysis.margin_t_max or not certified: delay_margin_reason says which. Of the unclamped "
          "arm's linearisation when clamp_active_at_target.")
      .def_property_readonly(
          "delay_margin_reason",
          [](const RootsResult& r) -> std::optional<std::string> {
            if (r.a.margins.delay_margin) return std::nullopt;
            return r.a.margins.margin_reason;
          },
          "Why delay_margin is None; None when it holds the margin.")
      .def_property_readonly(
          "clamp_active_at_target", [](const RootsResult& r) { return r.a.clamp_active_at_target; },
          "The tension clamp is active at the target (FB: every tension is zero there): the linearisation, its "
          "roots and its delay margin describe the unclamped arm, not the clamped one.")
      .def_property_readonly(
          "linearisation_describes", [](const RootsResult& r) { return r.a.linearisation_describes; },
          "'arm', or 'unclamped arm (the tension clamp is active at the target: ...)'.")
      .def_property_readonly(
          "clamped_target",
          [](const RootsResult& r) -> py::object {
            if (!r.a.clamped_target) return py::none();
            return to_python(io::clamped_target_json(*r.a.clamped_target), false);
          },
          "Where the clamp cuts muscles at zero tension at the target (FB): a dict with the clamped arm's mean-gain "
          "linearisation (mean_gain_verdict, mean_gain_delay_margin [s]), sector_gain [m], loop_hinf_norm [1/m], "
          "small_gain (bool) and small_gain_up_to_delay [s] (numerical); else None.")
      .def_property_readonly(
          "stable_intervals",
          [](const RootsResult& r) {
            return rows(r.a.margins.stable_intervals, 2,
                        [](const std::pair<double, double>& p, py::ssize_t k) { return k == 0 ? p.first : p.second; });
          },
          "Certified stable delay intervals, shape (k, 2) [s].")
      .def_property_readonly(
          "crossings",
          [](const RootsResult& r) {
            return rows(r.a.margins.crossings, 2,
                        [](const stability::Crossing& c, py::ssize_t k) { return k == 0 ? c.delay : c.omega; });
          },
          "Crossings of the imaginary axis: (delay [s], omega [rad/s]), shape (k, 2), by delay.")
      .def_property_readonly(
          "summary", [](const RootsResult& r) { return to_python(io::roots_json(r.a)); }, "roots.json as a dict.")
      .def_readonly("config", &RootsResult::config, "The configuration (mskstab.Config).")
      .def(
          "save",
          [](const RootsResult& r, const fs::path& out) {
            save_to(out, [&](const fs::path& d) { io::write_roots(d, r.a); });
          },
          py::arg("out"), "Writes roots.json into the directory `out`, as `mskstab roots --out` does.");
  m.def(
      "roots",
      [](const py::object& config, const std::vector<std::string>& overrides,
         const std::optional<std::string>& controller) {
        io::Config c = make_config(config, overrides);
        set_enum(c.setup.controller.kind, controller, "controller");
        c.validate();
        return run_released([c](const StopToken& stop) {
          return RootsResult{c,
                             within("analysis", [&] { return stability::roots_analysis(c.setup, c.analysis, stop); })};
        });
      },
      py::arg("config") = py::none(), py::arg("overrides") = std::vector<std::string>{}, py::kw_only(),
      py::arg("controller") = py::none(),
      (std::string(R"(Certified characteristic roots of the linearisation at the target and its delay margins
(mskstab roots): verdict, spectral_abscissa [1/s], roots (complex [1/s]), delay_margin [s],
stable_intervals (k, 2) [s], crossings (k, 2) [s, rad/s], summary (roots.json), save(out).

    controller: 'fbff', 'ff' or 'fb'; default: controller.kind.)") +
       kConfigArgs)
          .c_str());

  // ---- lk-map
  py::class_<LkMapResult>(m, "LkMapAnalysis",
                          R"(LK conditions (26)-(27) over the workspace grid, and LK-admissible diagonal gains.
Per grid point, shape (n,): c26, c27, delta, eta [N/m], eta_over_delta [1] (nan where delta <= 0),
max_delay [s] (inf where none binds); x, theta (n, 2) [m], [rad].
Gains: kp (nkp,) [N/m], kv (nkv,) [N s/m], lk_target, lk_workspace (nkv, nkp) bool.)")
      .def_property_readonly(
          "x",
          [](const LkMapResult& r) { return rows(r.a.grid, 2, [](const auto& p, py::ssize_t k) { return p.x[k]; }); },
          "Grid points (x, y), shape (n, 2) [m].")
      .def_property_readonly(
          "theta",
          [](const LkMapResult& r) {
            return rows(r.a.grid, 2, [](const auto& p, py::ssize_t k) { return p.theta[k]; });
          },
          "Joint angles of the grid points, shape (n, 2) [rad].")
      .def_property_readonly(
          "c26", [](const LkMapResult& r) { return column(r.a.points, [](const auto& p) { return p.c26; }); },
          "Left side of (26) at each point [N/m]; > 0 where it holds.")
      .def_property_readonly(
          "c27", [](const LkMapResult& r) { return column(r.a.points, [](const auto& p) { return p.c27; }); },
          "Left side of (27) [N/m].")
      .def_property_readonly(
          "delta", [](const LkMapResult& r) { return column(r.a.points, [](const auto& p) { return p.delta; }); },
          "delta of (28) [N/m].")
      .def_property_readonly(
          "eta", [](const LkMapResult& r) { return column(r.a.points, [](const auto& p) { return p.eta; }); },
          "eta of (28) [N/m].")
      .def_property_readonly(
          "eta_over_delta",
          [](const LkMapResult& r) { return column(r.a.points, [](const auto& p) { return p.eta_over_delta; }); },
          "eta / delta [1]; nan where delta <= 0.")
      .def_property_readonly(
          "max_delay",
          [](const LkMapResult& r) { return column(r.a.points, [](const auto& p) { return p.max_delay; }); },
          "Largest T with (26) and (27) [s]; inf where none binds.")
      .def_property_readonly(
          "kp", [](const LkMapResult& r) { return array1(r.a.admissible.kps); }, "Gain axis kp [N/m].")
      .def_property_readonly(
          "kv", [](const LkMapResult& r) { return array1(r.a.admissible.kvs); }, "Gain axis kv [N s/m].")
      .def_property_readonly(
          "lk_target",
          [](const LkMapResult& r) {
            return grid<bool>(r.a.admissible.at_target, r.a.admissible.kps.size(), r.a.admissible.kvs.size());
          },
          "(26) and (27) hold at the target, shape (nkv, nkp).")
      .def_property_readonly(
          "lk_workspace",
          [](const LkMapResult& r) {
            return grid<bool>(r.a.admissible.workspace, r.a.admissible.kps.size(), r.a.admissible.kvs.size());
          },
          "(26) and (27) hold over the whole workspace grid, shape (nkv, nkp).")
      .def_property_readonly(
          "summary", [](const LkMapResult& r) { return to_python(io::lk_map_summary(r.a)); }, "summary.json as a dict.")
      .def_readonly("config", &LkMapResult::config, "The configuration (mskstab.Config).")
      .def(
          "save",
          [](const LkMapResult& r, const fs::path& out, bool figures) {
            save_to(out, [&](const fs::path& d) { io::write_lk_map(d, r.a, figures_of(figures)); });
          },
          py::arg("out"), py::arg("figures") = false,
          "Writes lk_map.csv, lk_gains.csv, summary.json (and heat maps) into `out`, as `mskstab lk-map`.");
  const std::string sweep_args = R"(
    threads: worker threads (0 = all cores); the result does not depend on it.
    progress: report progress on stderr.)";
  m.def(
      "lk_map",
      [](const py::object& config, const std::vector<std::string>& overrides, long long threads, bool progress) {
        const io::Config c = make_config(config, overrides);
        const sweep::SweepOptions sw = sweep_options(threads, progress);
        return run_released([c, sw](const StopToken& stop) {
          return LkMapResult{c, within("analysis", [&] {
                               return stability::lk_map_analysis(c.setup, c.analysis, with_stop(sw, stop));
                             })};
        });
      },
      py::arg("config") = py::none(), py::arg("overrides") = std::vector<std::string>{}, py::kw_only(),
      py::arg("threads") = 0, py::arg("progress") = false,
      (std::string("LK conditions (26)-(27), delta, eta and the admissible delay over the workspace grid, and the\n"
                   "LK-admissible (kp, kv) (mskstab lk-map). Returns a mskstab.LkMapAnalysis.\n") +
       sweep_args + kConfigArgs)
          .c_str());

  // ---- charts
  const char* chart_doc = R"(
Each chart is a dict: 'gains' over kp (nx,) [N/m] x kv (ny,) [N s/m] at the configured delay, 'delays'
over T (nx,) [s] x kp (ny,) [N/m] at the configured kv; arrays of shape (ny, nx): spectral_abscissa
[1/s] (nan where undecided), stable (1, 0, nan = undecided), lk_target and (gains only) lk_workspace (two-joint arms only)
(bool), collocation_points. 'clamp_active_at_target' (bool) and 'linearisation_describes' (str): with the
clamp active at the target (FB: every tension zero there) the charts are of the unclamped arm.)";
  py::class_<ChartResult>(m, "ChartAnalysis",
                          (std::string("Stability charts of FB+FF and FB (mskstab chart).") + chart_doc).c_str())
      .def_property_readonly(
          "fbff",
          [](const ChartResult& r) {
            return py::dict("gains"_a = chart_dict(r.a.fbff.gains, "kp", "kv"),
                            "delays"_a = chart_dict(r.a.fbff.delays, "T", "kp"),
                            "clamp_active_at_target"_a = r.a.fbff.clamp_active_at_target,
                            "linearisation_describes"_a = r.a.fbff.linearisation_describes);
          },
          "FB+FF charts (configured gamma).")
      .def_property_readonly(
          "fb",
          [](const ChartResult& r) {
            return py::dict("gains"_a = chart_dict(r.a.fb.gains, "kp", "kv"),
                            "delays"_a = chart_dict(r.a.fb.delays, "T", "kp"),
                            "clamp_active_at_target"_a = r.a.fb.clamp_active_at_target,
                            "linearisation_describes"_a = r.a.fb.linearisation_describes);
          },
          "FB charts (K_ff = 0).")
      .def_property_readonly(
          "summary", [](const ChartResult& r) { return to_python(io::chart_summary(r.a)); }, "summary.json as a dict.")
      .def_readonly("config", &ChartResult::config, "The configuration (mskstab.Config).")
      .def(
          "save",
          [](const ChartResult& r, const fs::path& out, bool figures) {
            save_to(out, [&](const fs::path& d) { io::write_chart(d, r.a, figures_of(figures)); });
          },
          py::arg("out"), py::arg("figures") = false,
          "Writes chart_{gains,delay}_{fbff,fb}.csv, summary.json (and PNGs) into `out`, as `mskstab chart`.");
  m.def(
      "chart",
      [](const py::object& config, const std::vector<std::string>& overrides, long long threads, bool progress) {
        const io::Config c = make_config(config, overrides);
        const sweep::SweepOptions sw = sweep_options(threads, progress);
        return run_released([c, sw](const StopToken& stop) {
          return ChartResult{c, within("analysis", [&] {
                               return stability::chart_analysis(c.setup, c.analysis, with_stop(sw, stop));
                             })};
        });
      },
      py::arg("config") = py::none(), py::arg("overrides") = std::vector<std::string>{}, py::kw_only(),
      py::arg("threads") = 0, py::arg("progress") = false,
      (std::string("Certified spectral abscissa over (kp, kv) and (T, kp) for FB+FF and FB, with the LK boundary\n"
                   "(mskstab chart); analysis.chart_points per axis. Returns a mskstab.ChartAnalysis.\n") +
       chart_doc + "\n" + sweep_args + kConfigArgs)
          .c_str());

  // ---- potential
  py::class_<PotentialResult>(m, "PotentialAnalysis",
                              "Stationary points of the feedforward potential P (mskstab potential).")
      .def_property_readonly(
          "theta1", [](const PotentialResult& r) { return array1(r.a.theta1); }, "Grid axis theta1 [rad].")
      .def_property_readonly(
          "theta2", [](const PotentialResult& r) { return array1(r.a.theta2); }, "Grid axis theta2 [rad].")
      .def_property_readonly(
          "P", [](const PotentialResult& r) { return grid<double>(r.a.P, r.a.theta1.size(), r.a.theta2.size()); },
          "P on the grid, shape (n_theta2, n_theta1) [J].")
      .def_property_readonly(
          "unique_minimum", [](const PotentialResult& r) { return r.a.scan.unique_minimum_at_target; },
          "The target is P's unique minimum in the box.")
      .def_property_readonly(
          "summary", [](const PotentialResult& r) { return to_python(io::potential_json(r.a)); },
          "potential.json as a dict (stationary_points with theta [rad], x [m], type, P [J], ...).")
      .def_readonly("config", &PotentialResult::config, "The configuration (mskstab.Config).")
      .def(
          "save",
          [](const PotentialResult& r, const fs::path& out, bool figures) {
            save_to(out, [&](const fs::path& d) { io::write_potential(d, r.a, figures_of(figures)); });
          },
          py::arg("out"), py::arg("figures") = false,
          "Writes potential.json, potential_grid.csv (and the contour plot) into `out`, as `mskstab potential`.");
  m.def(
      "potential",
      [](const py::object& config, const std::vector<std::string>& overrides) {
        const io::Config c = make_config(config, overrides);
        return run_released([c](const StopToken& stop) {
          return PotentialResult{
              c, within("analysis", [&] { return stability::potential_analysis(c.setup, c.analysis, stop); })};
        });
      },
      py::arg("config") = py::none(), py::arg("overrides") = std::vector<std::string>{},
      (std::string("Every stationary point of P in the joint box, classified, and P on a grid (mskstab potential).\n"
                   "Returns a mskstab.PotentialAnalysis.\n") +
       kConfigArgs)
          .c_str());

  py::class_<PotentialMapResult>(
      m, "PotentialMapAnalysis",
      "Uniqueness of P's minimum over a grid of targets, both arrangements (mskstab potential-map).")
      .def_property_readonly(
          "maps",
          [](const PotentialMapResult& r) {
            py::dict d;
            for (const auto& pm : r.a.maps) {
              const py::ssize_t joints = pm.targets.empty() ? 2 : pm.targets.front().theta.size();
              d[py::str(pm.name)] = py::dict(
                  "x"_a = rows(pm.targets, 2, [](const auto& p, py::ssize_t k) { return p.x[k]; }),
                  "theta"_a = rows(pm.targets, joints, [](const auto& p, py::ssize_t k) { return p.theta[k]; }),
                  "v_d_positive"_a = flags(pm.cells, [](const auto& c) { return c.v_d_positive; }),
                  "hessian_pd"_a = flags(pm.cells, [](const auto& c) { return c.hessian_pd; }),
                  "unique_minimum"_a = flags(pm.cells, [](const auto& c) { return c.unique_minimum; }));
            }
            return d;
          },
          "{'default': ..., 'paper-printed': ...} (another arm: {its name: ...}): x (n, 2) [m], theta (n, joints) "
          "[rad]; v_d_positive, hessian_pd, unique_minimum (n,) bool.")
      .def_property_readonly(
          "summary", [](const PotentialMapResult& r) { return to_python(io::potential_map_summary(r.a)); },
          "summary.json as a dict.")
      .def_readonly("config", &PotentialMapResult::config, "The configuration (mskstab.Config).")
      .def(
          "save",
          [](const PotentialMapResult& r, const fs::path& out, bool figures) {
            save_to(out, [&](const fs::path& d) { io::write_potential_map(d, r.a, figures_of(figures)); });
          },
          py::arg("out"), py::arg("figures") = false, "Writes the files of `mskstab potential-map` into `out`.");
  m.def(
      "potential_map",
      [](const py::object& config, const std::vector<std::string>& overrides, long long threads, bool progress) {
        const io::Config c = make_config(config, overrides);
        const sweep::SweepOptions sw = sweep_options(threads, progress);
        return run_released([c, sw](const StopToken& stop) {
          return PotentialMapResult{
              c, within("analysis",
                        [&] { return stability::potential_map_analysis(c.setup, c.analysis, with_stop(sw, stop)); })};
        });
      },
      py::arg("config") = py::none(), py::arg("overrides") = std::vector<std::string>{}, py::kw_only(),
      py::arg("threads") = 0, py::arg("progress") = false,
      (std::string("Uniqueness of P's minimum for every target of a grid (analysis.target_grid_spacing [m]), for the\n"
                   "default and the paper-printed arrangements (another arm: its own muscles). Returns a\n"
                   "mskstab.PotentialMapAnalysis.\n") +
       sweep_args + kConfigArgs)
          .c_str());

  // ---- basin
  py::class_<BasinResult>(m, "BasinAnalysis",
                          R"(Convergence regions of the nonlinear delayed arm by simulation (mskstab basin).
maps: one dict per delay of the sweep (increasing): delay [s], fixed_end (2,) [m], spacing [m],
x (n, 2) [m] (start points, or targets with basin.over = 'targets'), convergence (n,) str (the verdict:
'converged', 'slow', 'not_converged'), why_not_converged (n,) str ('still_moving', 'at_rest_elsewhere',
'in_band_without_evidence', 'diverged', '' when converged, 'not simulated' for inferred cells), evidence
(n,) str ('local_decay', 'deep_in_band', 'none'), status_at_t_final (n,) str ('settled', 'not_settled',
'diverged'; inferred cells are 'settled' or 'not_settled' where they converge, else 'not inferred'), simulated (n,) bool, horizon (n,) [s] (the run the verdict comes from), settling_time (n,)
[s] (of that run), settling_time_1mm, settling_time_5mm (n,) [s] (of the run to t_final; nan when not
settled or not simulated), peak_tension (n,) [N], final_error (n,) [m], lk (n,) bool,
all_converge_radius and all_settled_radius [m] or None.
bisection_maps: the regional margin's bisection, in the order made, as maps.)")
      .def_property_readonly(
          "maps",
          [](const BasinResult& r) {
            py::list l;
            for (const auto& mp : r.a.sweep.maps) l.append(basin_map_dict(mp));
            return l;
          },
          "The maps, one per delay.")
      .def_property_readonly(
          "bisection_maps",
          [](const BasinResult& r) {
            py::list l;
            for (const auto& mp : r.a.sweep.bisection) l.append(basin_map_dict(mp));
            return l;
          },
          "The maps of the regional margin's bisection, in the order made.")
      .def_property_readonly(
          "regional_delay_margin", [](const BasinResult& r) { return r.a.sweep.regional_delay_margin; },
          "Largest delay up to which every start of the region converges [s]; None when there is none or none was "
          "looked for (one delay: summary['regional_delay_margin']['swept'] is False).")
      .def_property_readonly(
          "summary", [](const BasinResult& r) { return to_python(io::basin_summary(r.a)); }, "summary.json as a dict.")
      .def_readonly("config", &BasinResult::config, "The configuration (mskstab.Config).")
      .def(
          "save",
          [](const BasinResult& r, const fs::path& out, bool figures) {
            save_to(out, [&](const fs::path& d) { io::write_basin(d, r.a, figures_of(figures)); });
          },
          py::arg("out"), py::arg("figures") = false,
          "Writes basin.csv, delays.csv, gains.csv, summary.json (and PNGs) into `out`, as `mskstab basin`.");
  m.def(
      "basin",
      [](const py::object& config, const std::vector<std::string>& overrides,
         const std::optional<std::string>& controller, const std::optional<std::string>& over, long long threads,
         bool progress) {
        io::Config c = make_config(config, overrides);
        set_enum(c.setup.controller.kind, controller, "controller");
        set_enum(c.basin.over, over, "over");
        c.validate();
        const sweep::SweepOptions sw = sweep_options(threads, progress);
        return run_released([c, sw](const StopToken& stop) {
          return BasinResult{c, within("basin", [&] {
                               return basin::basin_analysis(c.setup, c.basin, c.analysis.roots, with_stop(sw, stop));
                             })};
        });
      },
      py::arg("config") = py::none(), py::arg("overrides") = std::vector<std::string>{}, py::kw_only(),
      py::arg("controller") = py::none(), py::arg("over") = py::none(), py::arg("threads") = 0,
      py::arg("progress") = false,
      (std::string(R"(Convergence regions by simulation over a sweep of delays ([basin] keys), with the regional delay
margin and the optional gain map. Returns a mskstab.BasinAnalysis.

    controller: 'fbff', 'ff' or 'fb'; default: controller.kind.
    over: 'starts' or 'targets'; default: basin.over.)") +
       sweep_args + kConfigArgs)
          .c_str());

  // ---- design
  py::class_<TuneResult>(m, "TuneResult", "A gain tuning (mskstab tune).")
      .def_property_readonly(
          "summary", [](const TuneResult& r) { return to_python(io::tune_json(r.r)); },
          "best.json as a dict (best gains, settling_time_1mm [s], peak_tension [N], ..., the paper's gains).")
      .def_property_readonly(
          "variables", [](const TuneResult& r) { return design::variable_names(r.r.options, r.r.muscles); },
          "Names of the tuned variables (columns of history_x).")
      .def_property_readonly(
          "history_objective",
          [](const TuneResult& r) { return column(r.r.summary.history, [](const auto& e) { return e.objective; }); },
          "Objective of every evaluation, in order [1].")
      .def_property_readonly(
          "history_max_violation",
          [](const TuneResult& r) {
            return column(r.r.summary.history, [](const auto& e) { return e.max_violation; });
          },
          "Largest constraint violation of every evaluation [1].")
      .def_property_readonly(
          "history_x",
          [](const TuneResult& r) {
            const auto n = static_cast<py::ssize_t>(design::variable_names(r.r.options, r.r.muscles).size());
            return rows(r.r.summary.history, n,
                        [](const auto& e, py::ssize_t k) { return e.x[static_cast<std::size_t>(k)]; });
          },
          "Variables of every evaluation, shape (evaluations, len(variables)) (units as named).")
      .def_property_readonly(
          "outcome", [](const TuneResult& r) { return r.r.resimulated; },
          "The best gains re-simulated (mskstab.Outcome).")
      .def_property_readonly(
          "paper_outcome", [](const TuneResult& r) { return r.r.paper; },
          "The configured FB+FF gains re-simulated the same way.")
      .def_readonly("config", &TuneResult::config, "The configuration (mskstab.Config).")
      .def(
          "save",
          [](const TuneResult& r, const fs::path& out, bool figures) {
            save_to(out, [&](const fs::path& d) { io::write_tune(d, r.r, r.config, figures_of(figures)); });
          },
          py::arg("out"), py::arg("figures") = false,
          "Writes best.json, history.csv (and convergence.png) into `out`, as `mskstab tune`.");
  m.def(
      "tune",
      [](const py::object& config, const std::vector<std::string>& overrides, const std::optional<std::string>& solver,
         const std::optional<std::string>& algorithm, bool progress) {
        io::Config c = make_config(config, overrides);
        set_enum(c.design.solver, solver, "solver");
        if (algorithm) c.design.nlopt.algorithm = *algorithm;
        c.validate();
        return run_released([c, progress](const StopToken& stop) {
          auto report = [progress](std::size_t n, double s) {
            if (progress) fmt::print(stderr, "tune: {}\n", design::tuning_progress(n, s));
          };
          return TuneResult{
              c, within("design", [&] { return design::tune(c.setup, c.design, c.analysis.roots, report, stop); })};
        });
      },
      py::arg("config") = py::none(), py::arg("overrides") = std::vector<std::string>{}, py::kw_only(),
      py::arg("solver") = py::none(), py::arg("algorithm") = py::none(), py::arg("progress") = false,
      (std::string(R"(Tunes kp, kv, gamma (or the [design] variables) against the simulated settling time and peak
tension, with the [design] constraints. Returns a mskstab.TuneResult.

    solver: 'nlopt' or 'ipopt'; default: design.solver.
    algorithm: NLopt global algorithm by name (e.g. 'GN_DIRECT_L'); default: design.nlopt.algorithm.
    progress: report progress on stderr.)") +
       kConfigArgs)
          .c_str());

  py::class_<ParetoResult>(m, "ParetoFront",
                           R"(Front of settling time against peak tension (mskstab pareto). Per point, shape (k,):
peak_max [N] (the bound), kp [N/m], kv [N s/m], gamma [N], settling_time_1mm [s] (nan when not
settled), peak_tension [N], feasible (bool).)")
      .def_property_readonly(
          "peak_max",
          [](const ParetoResult& r) { return column(r.f.points, [](const auto& p) { return p.peak_max; }); },
          "The bound P_max of each point [N].")
      .def_property_readonly(
          "kp", [](const ParetoResult& r) { return column(r.f.points, [](const auto& p) { return p.x[0]; }); },
          "kp [N/m].")
      .def_property_readonly(
          "kv", [](const ParetoResult& r) { return column(r.f.points, [](const auto& p) { return p.x[1]; }); },
          "kv [N s/m].")
      .def_property_readonly(
          "gamma", [](const ParetoResult& r) { return column(r.f.points, [](const auto& p) { return p.x[2]; }); },
          "gamma [N].")
      .def_property_readonly(
          "settling_time_1mm",
          [](const ParetoResult& r) {
            return column(r.f.points, [](const auto& p) { return value_or_nan(p.outcome.settling_time_1mm); });
          },
          "t_s(1 mm) re-simulated [s]; nan when not settled.")
      .def_property_readonly(
          "peak_tension",
          [](const ParetoResult& r) {
            return column(r.f.points, [](const auto& p) { return p.outcome.peak_tension; });
          },
          "Peak tension re-simulated [N].")
      .def_property_readonly(
          "feasible", [](const ParetoResult& r) { return flags(r.f.points, [](const auto& p) { return p.feasible; }); },
          "The point meets its constraints.")
      .def_property_readonly(
          "paper_fbff", [](const ParetoResult& r) { return r.f.paper_fbff; },
          "The configured FB+FF gains re-simulated (mskstab.Outcome).")
      .def_property_readonly(
          "paper_ff", [](const ParetoResult& r) { return r.f.paper_ff; },
          "FF at its configured gamma (mskstab.Outcome).")
      .def_property_readonly(
          "summary", [](const ParetoResult& r) { return to_python(io::pareto_json(r.f)); }, "pareto.json as a dict.")
      .def_readonly("config", &ParetoResult::config, "The configuration (mskstab.Config).")
      .def(
          "save",
          [](const ParetoResult& r, const fs::path& out, bool figures) {
            save_to(out, [&](const fs::path& d) { io::write_pareto(d, r.f, figures_of(figures)); });
          },
          py::arg("out"), py::arg("figures") = false,
          "Writes pareto.csv, pareto.json (and pareto.png) into `out`, as `mskstab pareto`.");
  m.def(
      "pareto",
      [](const py::object& config, const std::vector<std::string>& overrides, long long threads, bool progress) {
        const io::Config c = make_config(config, overrides);
        const sweep::SweepOptions sw = sweep_options(threads, progress);
        return run_released([c, sw, progress](const StopToken& stop) {
          auto report = [&](std::size_t i, const design::ParetoPoint& p, double s) {
            if (progress) fmt::print(stderr, "pareto: {}\n", design::progress_line(p, i, c.design.pareto_points, s));
          };
          return ParetoResult{c, within("design", [&] {
                                return design::pareto_front(c.setup, c.design, c.analysis.roots, report,
                                                            with_stop(sw, stop));
                              })};
        });
      },
      py::arg("config") = py::none(), py::arg("overrides") = std::vector<std::string>{}, py::kw_only(),
      py::arg("threads") = 0, py::arg("progress") = false,
      (std::string("Front of settling time against peak tension by the epsilon-constraint method, with the paper's\n"
                   "FB+FF and FF points (design.pareto_points points). With design.pareto_warm_start = false the\n"
                   "points are solved independently, on `threads` threads. Returns a mskstab.ParetoFront.\n") +
       sweep_args + kConfigArgs)
          .c_str());

  py::class_<ForceDesignResult>(m, "ForceDesignResult", "An internal-force design (mskstab design-force).")
      .def_property_readonly(
          "k_e", [](const ForceDesignResult& r) { return to_python(io::matrix(r.r.design.k_e)); },
          "Designed internal-force gains, one per muscle of the arm, shape (m,) [N].")
      .def_property_readonly(
          "summary", [](const ForceDesignResult& r) { return to_python(io::design_force_json(r.r)); },
          "design_force.json as a dict (k_e [N], per-target v_d [N] and K_ff eigenvalues [N m/rad], total_force [N], "
          "status, ...).")
      .def_readonly("config", &ForceDesignResult::config, "The configuration (mskstab.Config).")
      .def(
          "save",
          [](const ForceDesignResult& r, const fs::path& out) {
            save_to(out, [&](const fs::path& d) { io::write_design_force(d, r.r); });
          },
          py::arg("out"), "Writes design_force.json into `out`, as `mskstab design-force`.");
  m.def(
      "design_force",
      [](const py::object& config, const std::vector<std::string>& overrides) {
        const io::Config c = make_config(config, overrides);
        return run_released([c](const StopToken&) {
          return ForceDesignResult{
              c, within("force_design", [&] { return design::force_design_analysis(c.setup, c.force_design); })};
        });
      },
      py::arg("config") = py::none(), py::arg("overrides") = std::vector<std::string>{},
      (std::string("Internal-force design with Ipopt: least total internal force k_e subject to v_d >= v_min and\n"
                   "K_ff >= kappa I ([force_design]). Returns a mskstab.ForceDesignResult.\n") +
       kConfigArgs)
          .c_str());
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
