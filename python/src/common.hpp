// What every binding file of the Python module shares: the heavy calls run without the GIL and
// stopped by Ctrl-C, conversions of JSON and library results to Python and numpy, configurations
// from what the caller gives, and the sweep options of a call. No numerics here: only conversions.
#pragma once
#include <dlfcn.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <complex>
#include <condition_variable>
#include <filesystem>
#include <future>
#include <map>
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
namespace fs = std::filesystem;

namespace mskstab::python {

// ---- running heavy calls ----------------------------------------------------------------------

// Heavy calls in flight, across Python threads, by their stop sources: a Ctrl-C stops the call it
// interrupts; the interpreter's exit stops them all (cancel_calls_at_exit).
inline std::mutex g_calls_mutex;
inline std::condition_variable g_calls_done;
inline std::vector<const StopSource*> g_calls;
// Set when the interpreter exits (cancel_calls_at_exit): a call that ends after that, cancelled in a
// daemon thread, does not return into the interpreter that is being finalised.
inline std::atomic<bool> g_exiting{false};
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

// Progress text of the calls in flight (their sweeps' threads append to it), written to Python's
// sys.stderr by the waiting thread, with the GIL: a notebook shows it, as it does not the
// process's own stderr.
inline std::mutex g_progress_mutex;
inline std::string g_progress;
inline void progress_to_python(const std::string& text) {
  std::lock_guard<std::mutex> lock(g_progress_mutex);
  g_progress += text;
}
// Writes what is pending; the caller holds the GIL.
inline void flush_progress() {
  std::string text;
  {
    std::lock_guard<std::mutex> lock(g_progress_mutex);
    text.swap(g_progress);
  }
  if (text.empty()) return;
  try {
    const py::object err = py::module_::import("sys").attr("stderr");
    if (err.is_none()) return;
    err.attr("write")(text);
    err.attr("flush")();
  } catch (const py::error_already_set&) {  // a closed or odd sys.stderr: the progress is dropped
  }
}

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
    flush_progress();
    if (PyErr_CheckSignals() != 0) {  // a Python signal handler raised (KeyboardInterrupt)
      stop.request_stop();
      {
        py::gil_scoped_release release;
        done.wait();  // the work stops at its next safe point; its result or Cancelled is dropped
      }
      throw py::error_already_set();
    }
  }
  flush_progress();
  return done.get();
}

// At interpreter exit: cancel the calls still in flight (daemon threads) and wait for them, so that
// no worker outlives the interpreter.
inline void cancel_calls_at_exit() {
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
inline constexpr int kMaxDepth = io::kMaxNesting;

// ---- JSON -> Python -----------------------------------------------------------------------------

// The shape of a JSON array of numbers (nested, rectangular; null counts as a number: NaN), or empty.
inline std::optional<std::vector<py::ssize_t>> numeric_shape(const nlohmann::json& j) {
  if (j.is_number() || j.is_null()) return std::vector<py::ssize_t>{};
  if (!j.is_array() || j.empty()) return std::nullopt;
  auto first = numeric_shape(j[0]);
  if (!first) return std::nullopt;
  for (std::size_t i = 1; i < j.size(); ++i)
    if (numeric_shape(j[i]) != first) return std::nullopt;
  first->insert(first->begin(), static_cast<py::ssize_t>(j.size()));
  return first;
}
inline void flatten(const nlohmann::json& j, double*& out) {
  if (j.is_array()) {
    for (const auto& e : j) flatten(e, out);
    return;
  }
  *out++ = j.is_null() ? std::nan("") : j.get<double>();
}

// JSON as Python objects; with `arrays`, arrays of numbers become float numpy arrays (null -> nan).
inline py::object to_python(const nlohmann::json& j, bool arrays = true) {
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
// A closed choice per element as integer codes: the index of each value in its name table, whose
// names (names<E>()) say what each code means.
template <NamedEnum E>
py::list names() {
  py::list out;
  for (const auto& [v, name] : EnumNames<E>::table) out.append(std::string(name));
  return out;
}
template <class Seq, class Get>
py::array_t<std::int8_t> codes(const Seq& seq, Get get) {
  using E = std::decay_t<decltype(get(*std::begin(seq)))>;
  py::array_t<std::int8_t> out(static_cast<py::ssize_t>(std::size(seq)));
  auto a = out.mutable_unchecked<1>();
  py::ssize_t i = 0;
  for (const auto& e : seq) {
    const E value = get(e);
    const auto& table = EnumNames<E>::table;
    a(i++) = static_cast<std::int8_t>(
        std::find_if(table.begin(), table.end(), [&](const auto& p) { return p.first == value; }) - table.begin());
  }
  return out;
}

inline double value_or_nan(const std::optional<double>& v) { return v ? *v : std::nan(""); }
inline double verdict_value(stability::Verdict v) {
  return v == stability::Verdict::Stable ? 1.0 : v == stability::Verdict::Unstable ? 0.0 : std::nan("");
}

// ---- configurations ---------------------------------------------------------------------------

// A Python str as UTF-8; a str that has none (a lone surrogate such as '\ud800') is bad input.
inline std::string utf8(py::handle s, const std::string& key) {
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
inline void fill_table(toml::table& t, const py::dict& d, const std::string& prefix, int depth = 0);
inline void push_value(toml::array& out, py::handle v, const std::string& key, int depth, bool listed = false) {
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
inline void fill_table(toml::table& t, const py::dict& d, const std::string& prefix, int depth) {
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

inline std::string dict_to_toml(const py::dict& d) {
  toml::table t;
  fill_table(t, d, "");
  std::ostringstream os;
  os << t;
  return os.str();
}

// An old key read under its new name (io::renamed_keys): a FutureWarning, shown by default.
inline void warn_renamed(const std::string& text) {
  if (PyErr_WarnEx(PyExc_FutureWarning, text.c_str(), 1) != 0) throw py::error_already_set();
}

// A copy of `c` with the `key=value` overrides applied, as --set applies them (validated).
inline io::Config with_overrides(const io::Config& c, const std::vector<std::string>& overrides) {
  return io::config_from_toml_string(io::to_toml_string(c), overrides, "<Config>", warn_renamed);
}

// A configuration from what the caller gave: None (the paper's), a Config, a dict, or a path to a
// TOML file; then the `key=value` overrides, as `--set` applies them.
inline io::Config make_config(const py::object& source, const std::vector<std::string>& overrides) {
  if (source.is_none()) return io::load_config(std::nullopt, overrides, warn_renamed);
  if (py::isinstance<io::Config>(source)) {
    const auto& c = source.cast<const io::Config&>();
    return overrides.empty() ? c : with_overrides(c, overrides);
  }
  if (py::isinstance<py::dict>(source))
    return io::config_from_toml_string(dict_to_toml(py::reinterpret_borrow<py::dict>(source)), overrides, "<dict>",
                                       warn_renamed);
  if (py::isinstance<py::str>(source) || py::hasattr(source, "__fspath__"))
    return io::load_config(fs::path(py::module_::import("os").attr("fspath")(source).cast<std::string>()), overrides,
                           warn_renamed);
  throw py::type_error("config must be None, a mskstab.Config, a dict, or a path to a TOML file");
}

// The directory of this extension module (mskstab/_core...so), found from one of its own addresses.
inline fs::path package_dir() {
  Dl_info info{};
  if (dladdr(reinterpret_cast<const void*>(&package_dir), &info) == 0 || info.dli_fname == nullptr) return {};
  return fs::path(info.dli_fname).parent_path();
}

// Figures drawn (or not) as the command line draws them, by the package's copy of plots.py (the
// build copies it beside _core, and an install installs it there), or this build's scripts/.
// `format`: "png", "pdf", "svg" or several, comma-separated; `dpi`: the PNGs' resolution.
inline io::Figures figures_of(bool draw, const std::string& format = "png", int dpi = 130) {
  io::Figures f(draw);
  f.formats = io::split_formats(format);
  f.dpi = dpi;
  f.validate("format", "dpi");
  const fs::path dir = package_dir();
  std::error_code ec;
  f.plot_dir = !dir.empty() && fs::is_regular_file(dir / "plots.py", ec) ? dir : fs::path(MSKSTAB_PLOT_DIR);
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

// The sweep options of a call; its stop is added by run_released's worker (with_stop).
inline sweep::SweepOptions sweep_options(long long threads, bool progress) {
  require(threads >= 0 && threads <= sweep::SweepOptions::kMaxThreads,
          "Invalid option: threads = {}; it must lie in [0, {}] (0 = all cores).", threads,
          sweep::SweepOptions::kMaxThreads);
  sweep::SweepOptions s;
  s.threads = static_cast<unsigned>(threads);
  s.progress = progress;
  if (progress) s.progress_sink = progress_to_python;
  s.validate();
  return s;
}
inline sweep::SweepOptions with_stop(sweep::SweepOptions s, const StopToken& stop) {
  s.context.stop = stop;
  return s;
}

inline constexpr const char* kSweepArgs = R"(
    threads: worker threads (0 = the cores this process may use); the result does not depend on it.
    progress: report progress on sys.stderr (a notebook shows it).)";
inline constexpr const char* kConfigArgs = R"(
    config: None (the paper's configuration), a mskstab.Config, a dict ({"controller": {"delay": 0.2}}
        or {"controller.delay": 0.2}), or the path of a TOML file (as configs/paper.toml).
    overrides: "key=value" strings applied in order, as the command line's --set.)";

// One binding function per library module (bind_<module>.cpp), called by module.cpp.
void bind_config(py::module_& m);
void bind_model(py::module_& m);
void bind_simulation(py::module_& m);
void bind_stability(py::module_& m);
void bind_basin(py::module_& m);
void bind_design(py::module_& m);

}  // namespace mskstab::python
