#include "mskstab/io/config.hpp"

#include <cmath>
#include <fstream>
#include <limits>
#include <set>
#include <sstream>

#include <fmt/ranges.h>
#include <nlohmann/json.hpp>
#include <toml++/toml.h>

#include "mskstab/error.hpp"

#ifndef MSKSTAB_CONFIG_DIR
#define MSKSTAB_CONFIG_DIR "configs"
#endif

namespace mskstab::io {

namespace {

std::string describe(const toml::node& n) {
  std::ostringstream os;
  if (n.is_string()) os << '"' << *n.value<std::string>() << '"';
  else if (n.is_table()) os << "a table";
  else n.visit([&](auto&& v) { os << v; });
  return os.str();
}

// Reads one TOML table, remembering which keys were used, so that unknown keys are reported.
class Reader {
 public:
  Reader(const toml::table& t, std::string path) : t_(t), path_(std::move(path)) {}

  std::string key(const std::string& k) const { return path_.empty() ? k : path_ + "." + k; }

  const toml::node* find(const std::string& k) {
    used_.insert(k);
    return t_.get(k);
  }

  void number(const std::string& k, double& out, const char* unit) {
    if (const toml::node* n = find(k)) {
      if (auto v = n->value<double>(); v && (n->is_floating_point() || n->is_integer())) out = *v;
      else throw InputError(fmt::format("Invalid configuration: {} = {}; it must be a number ({}).", key(k), describe(*n), unit));
    }
  }
  template <class Int>
  void integer(const std::string& k, Int& out) {
    if (const toml::node* n = find(k)) {
      auto v = n->value<int64_t>();
      if (!n->is_integer() || !v || *v < 1)
        throw InputError(fmt::format("Invalid configuration: {} = {}; it must be a whole number >= 1.", key(k), describe(*n)));
      out = static_cast<std::size_t>(*v);
    }
  }
  void boolean(const std::string& k, bool& out) {
    if (const toml::node* n = find(k)) {
      if (!n->is_boolean())
        throw InputError(fmt::format("Invalid configuration: {} = {}; it must be true or false.", key(k), describe(*n)));
      out = *n->value<bool>();
    }
  }
  bool string(const std::string& k, std::string& out) {
    if (const toml::node* n = find(k)) {
      if (!n->is_string())
        throw InputError(fmt::format("Invalid configuration: {} = {}; it must be a string.", key(k), describe(*n)));
      out = *n->value<std::string>();
      return true;
    }
    return false;
  }
  // A fixed-length array of numbers; `allow_scalar` accepts one number for all entries.
  template <std::size_t N, class Out>
  bool numbers(const std::string& k, Out& out, const char* unit, bool allow_scalar = false) {
    const toml::node* n = find(k);
    if (!n) return false;
    if (allow_scalar && (n->is_floating_point() || n->is_integer())) {
      for (std::size_t i = 0; i < N; ++i) out[i] = *n->value<double>();
      return true;
    }
    const toml::array* a = n->as_array();
    if (!a || a->size() != N)
      throw InputError(fmt::format("Invalid configuration: {} = {}; it must be an array of {} numbers ({}){}.", key(k),
                                   describe(*n), N, unit, allow_scalar ? " or one number" : ""));
    for (std::size_t i = 0; i < N; ++i) {
      const toml::node& e = *a->get(i);
      if (!(e.is_floating_point() || e.is_integer()))
        throw InputError(fmt::format("Invalid configuration: {}[{}] = {}; it must be a number ({}).", key(k), i + 1,
                                     describe(e), unit));
      out[i] = *e.value<double>();
    }
    return true;
  }
  // A sub-table, or nullptr; an entry of another type is an error.
  const toml::table* table(const std::string& k) {
    const toml::node* n = find(k);
    if (!n) return nullptr;
    if (!n->is_table()) throw InputError(fmt::format("Invalid configuration: {} = {}; it must be a table.", key(k), describe(*n)));
    return n->as_table();
  }
  void finish() const {
    for (auto&& [k, v] : t_) {
      const std::string name(k.str());
      if (!used_.count(name))
        throw InputError(fmt::format("Invalid configuration: unknown key {} (= {}); see configs/paper.toml for the keys.",
                                     key(name), describe(v)));
    }
  }

 private:
  const toml::table& t_;
  std::string path_;
  std::set<std::string> used_;
};

void read_gains(Reader& parent, const std::string& name, control::Gains& g) {
  const toml::table* t = parent.table(name);
  if (!t) return;
  Reader r(*t, "controller." + name);
  r.numbers<2>("Kp", g.kp, "N/m", true);
  r.numbers<2>("Kv", g.kv, "N s/m", true);
  r.number("gamma", g.gamma, "N");
  Vec6 k;
  if (r.numbers<6>("k_e", k, "N")) g.k_e = k;
  r.finish();
}

void read(const toml::table& root, Config& c) {
  Reader r(root, "");
  if (const toml::table* t = r.table("arm")) {
    Reader a(*t, "arm");
    auto& p = c.arm;
    const double L1 = p.L1, L2 = p.L2;
    bool lc1 = false, lc2 = false;
    a.number("m1", p.m1, "kg");
    a.number("m2", p.m2, "kg");
    a.number("L1", p.L1, "m");
    a.number("L2", p.L2, "m");
    a.number("I1", p.I1, "kg m^2");
    a.number("I2", p.I2, "kg m^2");
    a.number("D1", p.D1, "N m s/rad");
    a.number("D2", p.D2, "N m s/rad");
    if (t->contains("lc1")) { a.number("lc1", p.lc1, "m"); lc1 = true; }
    if (t->contains("lc2")) { a.number("lc2", p.lc2, "m"); lc2 = true; }
    // Centres of mass default to mid-link, also for changed lengths.
    if (!lc1 && p.L1 != L1) p.lc1 = p.L1 / 2;
    if (!lc2 && p.L2 != L2) p.lc2 = p.L2 / 2;
    a.finish();
  }
  if (const toml::table* t = r.table("muscles")) {
    Reader m(*t, "muscles");
    auto& mc = c.muscles;
    m.string("arrangement", mc.arrangement);
    m.numbers<4>("h", mc.table.h, "m", true);
    m.numbers<4>("d", mc.table.d, "m", true);
    m.numbers<4>("s", mc.table.s, "m", true);
    m.numbers<4>("t", mc.table.t, "m", true);
    m.numbers<4>("u", mc.table.u, "m", true);
    m.numbers<4>("b", mc.table.b, "m", true);
    if (const toml::node* n = m.find("custom")) {
      const toml::array* arr = n->as_array();
      if (!arr || arr->size() != 6 || !arr->is_array_of_tables())
        throw InputError(fmt::format("Invalid configuration: muscles.custom = {}; it must be six [[muscles.custom]] tables.",
                                     describe(*n)));
      std::array<model::MuscleAttachment, 6> att;
      for (std::size_t i = 0; i < 6; ++i) {
        const std::string path = fmt::format("muscles.custom[{}]", i + 1);
        Reader e(*arr->get(i)->as_table(), path);
        std::string ob = "base", ib = "link1";
        e.string("origin_body", ob);
        e.string("insertion_body", ib);
        att[i].origin_body = model::parse_body(ob, path + ".origin_body");
        att[i].insertion_body = model::parse_body(ib, path + ".insertion_body");
        if (!e.numbers<2>("origin", att[i].origin, "m") || !e.numbers<2>("insertion", att[i].insertion, "m"))
          throw InputError(fmt::format("Invalid configuration: {} needs both origin and insertion ([x, y] in m).", path));
        e.finish();
      }
      mc.custom = att;
    }
    m.finish();
  }
  if (const toml::table* t = r.table("controller")) {
    Reader k(*t, "controller");
    auto& o = c.controller;
    std::string type;
    if (k.string("type", type)) o.kind = control::parse_controller(type);
    k.number("delay", o.delay, "s");
    k.boolean("clamp", o.clamp);
    k.number("tension_max", o.tension_max, "N");
    k.number("camera_rate", o.camera_rate, "Hz");
    read_gains(k, "fbff", o.fbff);
    read_gains(k, "ff", o.ff);
    read_gains(k, "fb", o.fb);
    k.finish();
  }
  if (const toml::table* t = r.table("scenario")) {
    Reader s(*t, "scenario");
    auto& sc = c.scenario;
    s.numbers<2>("x0", sc.x0, "m");
    s.numbers<2>("x_d", sc.x_d, "m");
    s.number("t_final", sc.t_final, "s");
    std::string branch;
    if (s.string("branch", branch)) sc.branch = model::parse_branch(branch);
    s.number("settle_eps", c.solver.settle_eps, "m");
    s.finish();
  }
  if (const toml::table* t = r.table("solver")) {
    Reader s(*t, "solver");
    auto& so = c.solver;
    std::string method;
    if (s.string("method", method)) so.dde.method = simulation::parse_method(method);
    s.number("step", so.dde.step, "s");
    s.number("abs_tol", so.dde.abs_tol, "1");
    s.number("rel_tol", so.dde.rel_tol, "1");
    s.number("initial_step", so.dde.initial_step, "s");
    s.integer("max_steps", so.dde.max_steps);
    s.number("max_joint_speed", so.max_joint_speed, "rad/s");
    s.number("sample", so.sample, "s");
    s.finish();
  }
  if (const toml::table* t = r.table("analysis")) {
    Reader a(*t, "analysis");
    auto& o = c.analysis;
    a.number("grid_spacing", o.grid_spacing, "m");
    a.number("singular_band", o.singular_band, "1");
    a.number("b1_radius", o.b1_radius, "rad");
    a.integer("collocation_points", o.roots.collocation_points);
    a.integer("max_collocation_points", o.roots.max_collocation_points);
    a.integer("max_contour_evaluations", o.roots.max_contour_evaluations);
    a.integer("max_crossings", o.roots.max_crossings);
    a.integer("root_count", o.roots.count);
    a.number("margin_t_max", o.margin_t_max, "s");
    std::array<double, 2> range;
    if (a.numbers<2>("kp_range", range, "N/m")) std::tie(o.kp_min, o.kp_max) = std::pair(range[0], range[1]);
    if (a.numbers<2>("kv_range", range, "N s/m")) std::tie(o.kv_min, o.kv_max) = std::pair(range[0], range[1]);
    if (a.numbers<2>("delay_range", range, "s")) std::tie(o.t_min, o.t_max) = std::pair(range[0], range[1]);
    a.integer("chart_points", o.chart_points);
    a.number("target_grid_spacing", o.target_grid_spacing, "m");
    if (a.numbers<2>("potential_grid", range, "nodes")) {
      o.potential.grid_theta1 = static_cast<int>(range[0]);
      o.potential.grid_theta2 = static_cast<int>(range[1]);
    }
    a.number("potential_edge", o.potential.edge, "rad");
    a.finish();
  }
  if (const toml::table* t = r.table("design")) {
    Reader d(*t, "design");
    auto& o = c.design;
    std::string text;
    if (d.string("variables", text)) {
      require(text == "uniform" || text == "diagonal" || text == "force",
              "Invalid design: design.variables = \"{}\"; it must be \"uniform\", \"diagonal\" or \"force\".", text);
      o.variables = text == "uniform" ? design::Variables::Uniform : text == "diagonal" ? design::Variables::Diagonal : design::Variables::Force;
    }
    std::array<double, 2> range;
    if (d.numbers<2>("kp_bounds", range, "N/m")) std::tie(o.kp_min, o.kp_max) = std::pair(range[0], range[1]);
    if (d.numbers<2>("kv_bounds", range, "N s/m")) std::tie(o.kv_min, o.kv_max) = std::pair(range[0], range[1]);
    if (d.numbers<2>("gamma_bounds", range, "N")) std::tie(o.gamma_min, o.gamma_max) = std::pair(range[0], range[1]);
    if (d.numbers<2>("k_e_bounds", range, "N")) std::tie(o.k_e_min, o.k_e_max) = std::pair(range[0], range[1]);
    if (d.string("criterion", text)) {
      require(text == "settling" || text == "peak" || text == "weighted",
              "Invalid design: design.criterion = \"{}\"; it must be \"settling\", \"peak\" or \"weighted\".", text);
      o.criterion = text == "settling" ? design::Criterion::Settling : text == "peak" ? design::Criterion::Peak : design::Criterion::Weighted;
    }
    d.number("settle_eps", o.settle_eps, "m");
    d.number("settle_margin", o.settle_margin, "1");
    d.number("peak_max", o.peak_max, "N");
    d.number("settling_max", o.settling_max, "s");
    if (d.numbers<2>("weights", range, "1")) std::tie(o.weight_time, o.weight_peak) = std::pair(range[0], range[1]);
    d.boolean("no_clamp", o.no_clamp);
    d.number("clamp_margin", o.clamp_margin, "N");
    d.boolean("stability", o.stability);
    d.number("decay_margin", o.decay_margin, "1/s");
    d.boolean("lk_at_target", o.lk_at_target);
    if (d.string("aggregate", text)) {
      require(text == "worst" || text == "mean", "Invalid design: design.aggregate = \"{}\"; it must be \"worst\" or \"mean\".", text);
      o.worst_case = text == "worst";
    }
    if (const toml::node* n = d.find("scenario")) {
      const toml::array* arr = n->as_array();
      require(arr && arr->is_array_of_tables(), "Invalid configuration: design.scenario = {}; it must be [[design.scenario]] tables.", describe(*n));
      o.scenarios.clear();
      for (std::size_t i = 0; i < arr->size(); ++i) {
        Reader e(*arr->get(i)->as_table(), fmt::format("design.scenario[{}]", i + 1));
        design::DesignScenario sc{c.scenario.x0, c.scenario.x_d, c.controller.delay};
        e.numbers<2>("x0", sc.x0, "m");
        e.numbers<2>("x_d", sc.x_d, "m");
        e.number("delay", sc.delay, "s");
        e.finish();
        o.scenarios.push_back(sc);
      }
    }
    if (d.string("method", text)) o.method = simulation::parse_method(text);
    d.number("step", o.step, "s");
    d.string("solver", o.solver);
    d.string("algorithm", o.nlopt.algorithm);
    d.string("local_algorithm", o.nlopt.local_algorithm);
    d.integer("max_evaluations", o.nlopt.max_evaluations);
    d.integer("local_evaluations", o.nlopt.local_evaluations);
    d.integer("seed", o.nlopt.seed);
    d.integer("ipopt_iterations", o.ipopt.max_iterations);
    d.integer("pareto_points", o.pareto_points);
    if (d.numbers<2>("pareto_peak_range", range, "N")) std::tie(o.pareto_peak_min, o.pareto_peak_max) = std::pair(range[0], range[1]);
    if (const toml::table* f = d.table("force")) {
      Reader e(*f, "design.force");
      auto& fo = c.force;
      e.number("v_min", fo.v_min, "N");
      e.number("kappa", fo.kappa, "N m/rad");
      e.number("k_bound", fo.k_bound, "N");
      e.string("solver", fo.solver);
      if (const toml::node* n = e.find("targets")) {
        const toml::array* arr = n->as_array();
        require(arr != nullptr, "Invalid configuration: design.force.targets = {}; it must be an array of [x, y] pairs (m).", describe(*n));
        fo.targets.clear();
        for (std::size_t i = 0; i < arr->size(); ++i) {
          const toml::array* pt = arr->get(i)->as_array();
          require(pt && pt->size() == 2 && pt->get(0)->is_number() && pt->get(1)->is_number(),
                  "Invalid configuration: design.force.targets[{}]; it must be [x, y] in m.", i + 1);
          fo.targets.emplace_back(*pt->get(0)->value<double>(), *pt->get(1)->value<double>());
        }
      }
      e.finish();
    }
    d.finish();
  }
  r.finish();
}

// Applies "a.b.c=value" to the table; the value is TOML (a bare word is taken as a string).
void apply_override(toml::table& root, const std::string& assignment) {
  const auto eq = assignment.find('=');
  require(eq != std::string::npos && eq > 0,
          "Invalid override: --set {}; it must have the form key=value (for example controller.delay=0.2).", assignment);
  std::string key = assignment.substr(0, eq), text = assignment.substr(eq + 1);
  auto trim = [](std::string& s) {
    s.erase(0, s.find_first_not_of(" \t"));
    s.erase(s.find_last_not_of(" \t") + 1);
  };
  trim(key);
  trim(text);
  toml::table parsed;
  try {
    parsed = toml::parse("v = " + text);
  } catch (const toml::parse_error&) {
    parsed = toml::table{{"v", text}};  // e.g. controller.type=fb
  }
  toml::table* t = &root;
  std::size_t start = 0;
  for (;;) {
    const auto dot = key.find('.', start);
    const std::string part = key.substr(start, dot == std::string::npos ? std::string::npos : dot - start);
    require(!part.empty(), "Invalid override: --set {}; the key has an empty part.", assignment);
    if (dot == std::string::npos) {
      t->insert_or_assign(part, *parsed.get("v"));
      return;
    }
    toml::node* next = t->get(part);
    if (!next) next = &t->insert(part, toml::table{}).first->second;
    require(next->is_table(), "Invalid override: --set {}; {} is not a table.", assignment, key.substr(0, dot));
    t = next->as_table();
    start = dot + 1;
  }
}

Config from_table(toml::table& root, const std::vector<std::string>& overrides) {
  for (const auto& o : overrides) apply_override(root, o);
  Config c;
  read(root, c);
  c.validate();
  return c;
}

toml::array arr(const auto& v, std::size_t n) {
  toml::array a;
  for (std::size_t i = 0; i < n; ++i) a.push_back(v[i]);
  return a;
}

toml::table gains_table(const control::Gains& g, bool fb, bool ff) {
  toml::table t;
  if (fb) {
    t.insert("Kp", arr(g.kp, 2));
    t.insert("Kv", arr(g.kv, 2));
  }
  if (ff) {
    t.insert("gamma", g.gamma);
    if (g.k_e) t.insert("k_e", arr(*g.k_e, 6));
  }
  return t;
}

toml::table to_table(const Config& c) {
  const auto& a = c.arm;
  toml::table arm{{"m1", a.m1}, {"m2", a.m2}, {"L1", a.L1}, {"L2", a.L2}, {"I1", a.I1},
                  {"I2", a.I2}, {"D1", a.D1}, {"D2", a.D2}, {"lc1", a.lc1}, {"lc2", a.lc2}};
  const auto& T = c.muscles.table;
  toml::table muscles{{"arrangement", c.muscles.arrangement}, {"h", arr(T.h, 4)}, {"d", arr(T.d, 4)},
                      {"s", arr(T.s, 4)}, {"t", arr(T.t, 4)}, {"u", arr(T.u, 4)}, {"b", arr(T.b, 4)}};
  if (c.muscles.custom) {
    toml::array list;
    for (const auto& m : *c.muscles.custom)
      list.push_back(toml::table{{"origin_body", model::to_string(m.origin_body)}, {"origin", arr(m.origin, 2)},
                                 {"insertion_body", model::to_string(m.insertion_body)}, {"insertion", arr(m.insertion, 2)}});
    muscles.insert("custom", list);
  }
  const auto& o = c.controller;
  toml::table controller{{"type", control::to_string(o.kind)}, {"delay", o.delay}, {"clamp", o.clamp},
                         {"camera_rate", o.camera_rate}};
  if (std::isfinite(o.tension_max)) controller.insert("tension_max", o.tension_max);
  controller.insert("fbff", gains_table(o.fbff, true, true));
  controller.insert("ff", gains_table(o.ff, false, true));
  controller.insert("fb", gains_table(o.fb, true, false));
  const auto& s = c.scenario;
  toml::table scenario{{"x0", arr(s.x0, 2)}, {"x_d", arr(s.x_d, 2)}, {"t_final", s.t_final},
                       {"branch", model::to_string(s.branch)}, {"settle_eps", c.solver.settle_eps}};
  const auto& d = c.solver.dde;
  toml::table solver{{"method", simulation::to_string(d.method)}, {"step", d.step}, {"abs_tol", d.abs_tol},
                     {"rel_tol", d.rel_tol}, {"initial_step", d.initial_step},
                     {"max_steps", static_cast<int64_t>(d.max_steps)}, {"max_joint_speed", c.solver.max_joint_speed},
                     {"sample", c.solver.sample}};
  const auto& an = c.analysis;
  toml::table analysis{{"grid_spacing", an.grid_spacing},
                       {"singular_band", an.singular_band},
                       {"b1_radius", an.b1_radius},
                       {"collocation_points", an.roots.collocation_points},
                       {"max_collocation_points", an.roots.max_collocation_points},
                       {"max_contour_evaluations", static_cast<int64_t>(an.roots.max_contour_evaluations)},
                       {"max_crossings", an.roots.max_crossings},
                       {"root_count", an.roots.count},
                       {"margin_t_max", an.margin_t_max},
                       {"kp_range", toml::array{an.kp_min, an.kp_max}},
                       {"kv_range", toml::array{an.kv_min, an.kv_max}},
                       {"delay_range", toml::array{an.t_min, an.t_max}},
                       {"chart_points", an.chart_points},
                       {"target_grid_spacing", an.target_grid_spacing},
                       {"potential_grid", toml::array{an.potential.grid_theta1, an.potential.grid_theta2}},
                       {"potential_edge", an.potential.edge}};
  const auto& dz = c.design;
  toml::table design{
      {"variables", dz.variables == design::Variables::Uniform ? "uniform" : dz.variables == design::Variables::Diagonal ? "diagonal" : "force"},
      {"kp_bounds", toml::array{dz.kp_min, dz.kp_max}}, {"kv_bounds", toml::array{dz.kv_min, dz.kv_max}},
      {"gamma_bounds", toml::array{dz.gamma_min, dz.gamma_max}}, {"k_e_bounds", toml::array{dz.k_e_min, dz.k_e_max}},
      {"criterion", dz.criterion == design::Criterion::Settling ? "settling" : dz.criterion == design::Criterion::Peak ? "peak" : "weighted"},
      {"settle_eps", dz.settle_eps}, {"settle_margin", dz.settle_margin}, {"weights", toml::array{dz.weight_time, dz.weight_peak}}, {"no_clamp", dz.no_clamp}, {"clamp_margin", dz.clamp_margin},
      {"stability", dz.stability}, {"decay_margin", dz.decay_margin}, {"lk_at_target", dz.lk_at_target},
      {"aggregate", dz.worst_case ? "worst" : "mean"}, {"method", simulation::to_string(dz.method)}, {"step", dz.step},
      {"solver", dz.solver}, {"algorithm", dz.nlopt.algorithm}, {"local_algorithm", dz.nlopt.local_algorithm},
      {"max_evaluations", dz.nlopt.max_evaluations}, {"local_evaluations", dz.nlopt.local_evaluations},
      {"seed", static_cast<int64_t>(dz.nlopt.seed)}, {"ipopt_iterations", dz.ipopt.max_iterations},
      {"pareto_points", dz.pareto_points}, {"pareto_peak_range", toml::array{dz.pareto_peak_min, dz.pareto_peak_max}}};
  if (std::isfinite(dz.peak_max)) design.insert("peak_max", dz.peak_max);  // absent = no bound
  if (std::isfinite(dz.settling_max)) design.insert("settling_max", dz.settling_max);
  if (!dz.scenarios.empty()) {
    toml::array list;
    for (const auto& sc : dz.scenarios)
      list.push_back(toml::table{{"x0", arr(sc.x0, 2)}, {"x_d", arr(sc.x_d, 2)}, {"delay", sc.delay}});
    design.insert("scenario", list);
  }
  toml::table force{{"v_min", c.force.v_min}, {"kappa", c.force.kappa}, {"k_bound", c.force.k_bound}, {"solver", c.force.solver}};
  if (!c.force.targets.empty()) {
    toml::array list;
    for (const auto& t : c.force.targets) list.push_back(arr(t, 2));
    force.insert("targets", list);
  }
  design.insert("force", force);
  return toml::table{{"arm", arm},           {"muscles", muscles}, {"controller", controller}, {"scenario", scenario},
                     {"solver", solver},     {"analysis", analysis}, {"design", design}};
}

}  // namespace

void Config::validate() const {
  arm.validate();
  muscles.table.validate();
  require(muscles.arrangement == "default" || muscles.arrangement == "paper-printed" || muscles.arrangement == "custom",
          "Invalid muscles: muscles.arrangement = \"{}\"; it must be \"default\", \"paper-printed\" or \"custom\".",
          muscles.arrangement);
  require(muscles.arrangement != "custom" || muscles.custom.has_value(),
          "Invalid muscles: muscles.arrangement = \"custom\" needs six [[muscles.custom]] entries.");
  controller.validate();
  require(std::isfinite(scenario.t_final) && scenario.t_final > 0,
          "Invalid scenario: scenario.t_final = {} s; it must be > 0.", scenario.t_final);
  for (int i = 0; i < 2; ++i) {
    require(std::isfinite(scenario.x0[i]), "Invalid scenario: scenario.x0[{}] = {} m; it must be finite.", i + 1, scenario.x0[i]);
    require(std::isfinite(scenario.x_d[i]), "Invalid scenario: scenario.x_d[{}] = {} m; it must be finite.", i + 1, scenario.x_d[i]);
  }
  solver.validate(controller.delay);
  analysis.validate();
  design.validate();
  force.validate();
}

Config paper_config() { return Config{}; }

Config config_from_toml_string(const std::string& text, const std::vector<std::string>& overrides,
                               const std::string& source) {
  toml::table root;
  try {
    root = toml::parse(text, source);
  } catch (const toml::parse_error& e) {
    throw InputError(fmt::format("Invalid configuration: {} line {}: {}", source, e.source().begin.line, e.description()));
  }
  return from_table(root, overrides);
}

Config load_config(const std::optional<std::filesystem::path>& file, const std::vector<std::string>& overrides) {
  if (!file) {
    toml::table root;
    return from_table(root, overrides);
  }
  std::ifstream in(*file);
  require(in.good(), "Invalid configuration: --config {}; the file cannot be read.", file->string());
  std::stringstream ss;
  ss << in.rdbuf();
  return config_from_toml_string(ss.str(), overrides, file->string());
}

Config with_overrides(const Config& c, const std::vector<std::string>& overrides) {
  toml::table root = to_table(c);
  return from_table(root, overrides);
}

std::string to_toml_string(const Config& c) {
  std::ostringstream os;
  os << to_table(c);
  return os.str();
}

nlohmann::json to_json(const Config& c) {
  std::ostringstream os;
  os << toml::json_formatter{to_table(c)};
  return nlohmann::json::parse(os.str());
}

model::ArmModel build_model(const Config& c) {
  model::ArmModel m;
  m.arm = c.arm;
  if (c.muscles.arrangement == "paper-printed") m.muscles = model::paper_printed_arrangement(c.arm, c.muscles.table);
  else if (c.muscles.arrangement == "custom") m.muscles = model::arrangement_from_attachments("custom", c.arm, *c.muscles.custom);
  else m.muscles = model::default_arrangement(c.arm, c.muscles.table);
  return m;
}

simulation::Scenario build_scenario(const Config& c) {
  simulation::Scenario s;
  s.model = build_model(c);
  s.controller = control::make_controller(s.model, c.controller, c.scenario.x_d, c.scenario.branch);
  s.x0 = c.scenario.x0;
  s.theta0 = model::inverse_kinematics(c.arm, c.scenario.x0, c.scenario.branch, "scenario.x0");
  s.t_final = c.scenario.t_final;
  s.options = c.solver;
  return s;
}

std::filesystem::path shipped_config_dir() {
  if (const char* env = std::getenv("MSKSTAB_CONFIG_DIR")) return env;
  return MSKSTAB_CONFIG_DIR;
}

}  // namespace mskstab::io
