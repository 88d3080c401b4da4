// Python bindings of the configuration (io::Config): read, changed, written, compared, pickled.
#include "common.hpp"

namespace mskstab::python {

void bind_config(py::module_& m) {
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
          [](const io::Config& c, const std::vector<std::string>& overrides) { return with_overrides(c, overrides); },
          py::arg("overrides"), "A copy with the 'key=value' overrides applied (as --set), validated.")
      .def(
          "apply", [](io::Config& c, const std::vector<std::string>& overrides) { c = with_overrides(c, overrides); },
          py::arg("overrides"),
          "Applies the 'key=value' overrides to this configuration in place (as --set), validated; on bad input "
          "it raises mskstab.InputError and stays as it was. Attribute assignment (c.controller.delay = 0.5) "
          "calls it.")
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
      "_configuration_keys",
      [] {
        py::list out;
        for (const io::ConfigKey& k : io::configuration_keys())
          out.append(py::make_tuple(k.key, k.kind == io::ConfigKey::Field           ? "field"
                                           : k.kind == io::ConfigKey::ArrayOfTables ? "array"
                                                                                    : "section"));
        return out;
      },
      "Every key and section of a configuration, dotted, with its kind: 'section', 'array' (of tables) or "
      "'field' (for Config's attribute access).");
  m.def(
      "paper_config", [] { return io::paper_config(); },
      "The paper's configuration (Tables I-IV with the specification's corrections; configs/paper.toml).");
}

}  // namespace mskstab::python
