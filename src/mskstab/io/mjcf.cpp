#include "mskstab/io/mjcf.hpp"

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <fstream>
#include <map>
#include <numbers>
#include <optional>
#include <set>
#include <sstream>

#include <fmt/format.h>
#include <pugixml.hpp>

#include "mskstab/error.hpp"
#include "mskstab/model/planar_arm.hpp"

namespace mskstab::io {

namespace {

// Numbers as the shortest text that reads back to the same double.
std::string num(double v) { return fmt::format("{}", v); }
std::string vec3(const Vec2& v) { return fmt::format("{} {} 0", v[0], v[1]); }

std::string names_field(std::size_t k) { return fmt::format("muscle_names[{}]", k); }

std::string site_name(const std::string& muscle, std::size_t point) {
  return fmt::format("{}_point{}", muscle, point + 1);
}

}  // namespace

std::string to_mjcf(const model::Chain& chain, const std::vector<model::MusclePath>& muscles, const std::string& name,
                    const std::vector<std::string>& muscle_names) {
  model::validate(chain, muscles);
  MSKSTAB_DEMAND(muscle_names.empty() || muscle_names.size() == muscles.size());
  if (!muscle_names.empty()) model::require_muscle_names(muscle_names, names_field, names_field);
  pugi::xml_document doc;
  pugi::xml_node root = doc.append_child("mujoco");
  root.append_attribute("model") = name.c_str();
  pugi::xml_node compiler = root.append_child("compiler");
  compiler.append_attribute("angle") = "radian";
  compiler.append_attribute("inertiafromgeom") = "false";
  root.append_child("option").append_attribute("gravity") = "0 0 0";

  // The bodies: the base (worldbody), then each link nested in the one before.
  const int n = chain.joints();
  std::vector<pugi::xml_node> body(n + 1);
  body[0] = root.append_child("worldbody");
  for (int i = 1; i <= n; ++i) {
    const model::Link& l = chain.links[i - 1];
    pugi::xml_node b = body[i - 1].append_child("body");
    b.append_attribute("name") = fmt::format("link{}", i).c_str();
    b.append_attribute("pos") = vec3(i == 1 ? Vec2::Zero() : Vec2(chain.links[i - 2].length, 0)).c_str();
    pugi::xml_node j = b.append_child("joint");
    j.append_attribute("name") = fmt::format("joint{}", i).c_str();
    j.append_attribute("type") = "hinge";
    j.append_attribute("axis") = "0 0 1";
    j.append_attribute("damping") = num(l.viscosity).c_str();
    pugi::xml_node in = b.append_child("inertial");
    in.append_attribute("pos") = vec3(l.com).c_str();
    in.append_attribute("mass") = num(l.mass).c_str();
    in.append_attribute("diaginertia") = fmt::format("{0} {0} {0}", l.inertia).c_str();
    body[i] = b;
  }
  const model::BodyPoint e = chain.effector();
  pugi::xml_node tip = body[e.body].append_child("site");
  tip.append_attribute("name") = "end_point";
  tip.append_attribute("pos") = vec3(e.point).c_str();

  pugi::xml_node tendons = root.append_child("tendon");
  pugi::xml_node actuators = root.append_child("actuator");
  for (std::size_t k = 0; k < muscles.size(); ++k) {
    const std::string muscle = muscle_names.empty() ? fmt::format("muscle{}", k + 1) : muscle_names[k];
    pugi::xml_node t = tendons.append_child("spatial");
    t.append_attribute("name") = muscle.c_str();
    for (std::size_t j = 0; j < muscles[k].points.size(); ++j) {
      const model::BodyPoint& p = muscles[k].points[j];
      pugi::xml_node s = body[p.body].append_child("site");
      s.append_attribute("name") = site_name(muscle, j).c_str();
      s.append_attribute("pos") = vec3(p.point).c_str();
      t.append_child("site").append_attribute("site") = site_name(muscle, j).c_str();
      for (std::size_t w = 0; w < muscles[k].wraps.size(); ++w) {
        const model::WrapCircle& c = muscles[k].wraps[w];
        if (c.segment != j + 1) continue;
        // A cylinder about z, collision off (mskstab's muscles touch nothing else), and its side site.
        const std::string geom = fmt::format("{}_wrap{}", muscle, w + 1);
        pugi::xml_node g = body[c.body].append_child("geom");
        g.append_attribute("name") = geom.c_str();
        g.append_attribute("type") = "cylinder";
        g.append_attribute("pos") = vec3(c.centre).c_str();
        g.append_attribute("size") = fmt::format("{} 0.02", c.radius).c_str();
        g.append_attribute("contype") = "0";
        g.append_attribute("conaffinity") = "0";
        pugi::xml_node tg = t.append_child("geom");
        tg.append_attribute("geom") = geom.c_str();
        if (c.side) {
          const std::string side = fmt::format("{}_side{}", muscle, w + 1);
          pugi::xml_node ss = body[c.body].append_child("site");
          ss.append_attribute("name") = side.c_str();
          ss.append_attribute("pos") = vec3(*c.side).c_str();
          tg.append_attribute("sidesite") = side.c_str();
        }
      }
    }
    pugi::xml_node a = actuators.append_child("general");
    a.append_attribute("name") = muscle.c_str();
    a.append_attribute("tendon") = muscle.c_str();
    a.append_attribute("gear") = "-1";  // MuJoCo's moment dL/dq = -W^T: a pulling tension is a positive control
  }
  std::ostringstream out;
  doc.save(out, "  ");
  return out.str();
}

namespace {

// The reader's state: the text (for line numbers) and the <default> classes.
class Reader {
 public:
  Reader(const std::string& text, std::string source) : text_(text), source_(std::move(source)) {}

  [[noreturn]] void fail(const pugi::xml_node& e, const std::string& what) const {
    const std::string name = e.attribute("name") ? fmt::format(" name=\"{}\"", e.attribute("name").value()) : "";
    throw InputError(fmt::format("Invalid MJCF: {}:{}: <{}{}> {}", source_, line(e), e.name(), name, what));
  }
  std::size_t line(const pugi::xml_node& e) const {
    const auto at = static_cast<std::size_t>(std::max<std::ptrdiff_t>(0, e.offset_debug()));
    return 1 + static_cast<std::size_t>(std::count(text_.begin(), text_.begin() + std::min(at, text_.size()), '\n'));
  }

  // <default> classes: for each class its parent and, per element kind, its attributes.
  void read_defaults(const pugi::xml_node& d, const std::string& parent) {
    const std::string name = d.attribute("class") ? d.attribute("class").value() : "main";
    Class& c = classes_[name];
    c.parent = parent;
    for (const pugi::xml_node& child : d.children()) {
      if (std::string(child.name()) == "default") {
        read_defaults(child, name);
        continue;
      }
      for (const pugi::xml_attribute& a : child.attributes()) c.attrs[child.name()][a.name()] = a.value();
    }
  }
  // An attribute of element e: its own, else its class's (the element's class, else the childclass
  // in force, else the top-level default "main"), else the parents' of that class.
  std::optional<std::string> attr(const pugi::xml_node& e, const char* key, const std::string& childclass) const {
    if (const pugi::xml_attribute a = e.attribute(key)) return a.value();
    std::string cls = e.attribute("class") ? e.attribute("class").value() : childclass.empty() ? "main" : childclass;
    while (!cls.empty()) {
      const auto c = classes_.find(cls);
      if (c == classes_.end()) fail(e, fmt::format("names the default class \"{}\", which is not defined.", cls));
      if (const auto kind = c->second.attrs.find(e.name()); kind != c->second.attrs.end())
        if (const auto v = kind->second.find(key); v != kind->second.end()) return v->second;
      cls = c->second.parent;
    }
    return std::nullopt;
  }
  // `count` finite numbers, or the fallback when absent.
  std::vector<double> numbers(const pugi::xml_node& e, const char* key, const std::string& cls, std::size_t count,
                              const std::vector<double>& fallback) const {
    return numbers_between(e, key, cls, count, count, fallback);
  }
  double number(const pugi::xml_node& e, const char* key, const std::string& cls, double fallback) const {
    return numbers(e, key, cls, 1, {fallback})[0];
  }
  // 1 to `most` finite numbers (a geom's size), or the fallback when absent.
  std::vector<double> some_numbers(const pugi::xml_node& e, const char* key, const std::string& cls, std::size_t most,
                                   const std::vector<double>& fallback) const {
    return numbers_between(e, key, cls, 1, most, fallback);
  }

 private:
  std::vector<double> numbers_between(const pugi::xml_node& e, const char* key, const std::string& cls,
                                      std::size_t least, std::size_t most, const std::vector<double>& fallback) const {
    const std::optional<std::string> v = attr(e, key, cls);
    if (!v) return fallback;
    std::istringstream in(*v);
    std::vector<double> out;
    for (double x; in >> x;) out.push_back(x);
    if (!in.eof() || out.size() < least || out.size() > most ||
        !std::all_of(out.begin(), out.end(), [](double x) { return std::isfinite(x); }))
      fail(e, least == most
                  ? fmt::format("has {}=\"{}\"; it must be {} finite number(s).", key, *v, most)
                  : fmt::format("has {}=\"{}\"; it must be {} to {} finite number(s).", key, *v, least, most));
    return out;
  }
  struct Class {
    std::string parent;
    std::map<std::string, std::map<std::string, std::string>> attrs;
  };
  const std::string& text_;
  std::string source_;
  std::map<std::string, Class> classes_{{"main", {}}};
};

constexpr double kPlanarTol = 1e-12;
bool zero(double x) { return std::abs(x) <= kPlanarTol; }

// How <compiler> writes orientations: angles in degrees or radians, and the axes of euler.
struct Orientation {
  bool degrees = true;           // angle="degree" (MuJoCo's default)
  std::string eulerseq = "xyz";  // three of x, y, z (X, Y, Z: extrinsic)
};

// The rotation about +z of element e's frame [rad] (quat, axisangle, euler, xyaxes or zaxis; 0
// without one). A rotation that tilts the frame out of the plane fails, naming the element.
double z_rotation(const Reader& r, const pugi::xml_node& e, const std::string& cls, const Orientation& o) {
  const double unit = o.degrees ? std::numbers::pi / 180 : 1.0;
  const auto tilted = [&](const char* key) {
    r.fail(e, fmt::format("is rotated ({}) out of the plane; a planar arm's frames turn about z only.", key));
  };
  std::vector<std::string> given;  // MuJoCo takes one orientation per element
  for (const char* k : {"quat", "axisangle", "euler", "xyaxes", "zaxis"})
    if (e.attribute(k)) given.emplace_back(k);
  if (given.size() > 1)
    r.fail(e, fmt::format("has {} orientations ({}); give one.", given.size(), fmt::join(given, ", ")));
  if (r.attr(e, "quat", cls)) {
    const std::vector<double> q = r.numbers(e, "quat", cls, 4, {});
    const double norm = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
    if (!(norm > 0)) r.fail(e, "has quat=\"0 0 0 0\"; a rotation's quaternion is not zero.");
    if (!zero(q[1] / norm) || !zero(q[2] / norm)) tilted("quat");
    return 2 * std::atan2(q[3], q[0]);
  }
  if (r.attr(e, "axisangle", cls)) {
    const std::vector<double> a = r.numbers(e, "axisangle", cls, 4, {});
    const double norm = std::sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]);
    if (!(norm > 0)) r.fail(e, "has axisangle with a zero axis.");
    if (a[3] == 0) return 0;  // no turn, whatever the axis
    if (!zero(a[0] / norm) || !zero(a[1] / norm)) tilted("axisangle");
    return (a[2] > 0 ? 1 : -1) * a[3] * unit;
  }
  if (r.attr(e, "euler", cls)) {
    const std::vector<double> a = r.numbers(e, "euler", cls, 3, {});
    double angle = 0;
    for (std::size_t k = 0; k < 3; ++k) {
      const char axis = static_cast<char>(std::tolower(static_cast<unsigned char>(o.eulerseq[k])));
      if (axis == 'z')
        angle += a[k];
      else if (!zero(a[k]))
        tilted("euler");
    }
    return angle * unit;
  }
  if (r.attr(e, "xyaxes", cls)) {
    const std::vector<double> a = r.numbers(e, "xyaxes", cls, 6, {});
    const double nx = std::hypot(a[0], a[1], a[2]);
    if (!(nx > 0) || !zero(a[2] / nx) || !zero(a[5] / std::max(nx, std::hypot(a[3], a[4], a[5]))) ||
        !(a[0] * a[4] - a[1] * a[3] > 0))
      tilted("xyaxes");
    return std::atan2(a[1], a[0]);
  }
  if (r.attr(e, "zaxis", cls)) {
    const std::vector<double> a = r.numbers(e, "zaxis", cls, 3, {});
    const double norm = std::hypot(a[0], a[1], a[2]);
    if (!(norm > 0) || !zero(a[0] / norm) || !zero(a[1] / norm) || !(a[2] > 0)) tilted("zaxis");
    return 0;  // the least rotation taking z to +z
  }
  return 0;
}

// Mass, first moment and inertia about the body's origin (z axis) summed over geoms.
struct GeomSums {
  double mass = 0, inertia = 0;  // [kg], [kg m^2] about the origin
  Vec2 moment = Vec2::Zero();    // sum of m p [kg m]
  void add(double m, const Vec2& p, double inertia_about_centre) {
    mass += m;
    moment += m * p;
    inertia += inertia_about_centre + m * p.squaredNorm();
  }
};

// One geom's part of its body's inertia, as MuJoCo's compiler computes it from geoms
// (inertiafromgeom): a solid of uniform density (the geom's `density`, default 1000 kg/m^3, or its
// `mass` over its volume) of its type and size; sphere, capsule and cylinder (along fromto in the
// plane, else along z), box and ellipsoid (axes along the body's, or turned about z). Geoms outside the compiler's
// inertiagrouprange [lo, hi] add nothing, nor do massless ones.
void add_geom_inertia(const Reader& r, const pugi::xml_node& e, const std::string& cls,
                      const std::array<int, 2>& groups, const Orientation& orientation, GeomSums& sums) {
  const int group = static_cast<int>(r.number(e, "group", cls, 0));
  if (group < groups[0] || group > groups[1]) return;
  const std::string type = r.attr(e, "type", cls).value_or("sphere");
  const std::vector<double> size = r.some_numbers(e, "size", cls, 3, {});
  const auto need = [&](std::size_t k) {
    if (size.size() < k)
      r.fail(e, fmt::format("has {} size number(s); a {} geom needs {} for its inertia.", size.size(), type, k));
  };
  for (double x : size)
    if (!(x > 0)) r.fail(e, fmt::format("has a size {} m; sizes are positive.", x));
  Vec2 pos = Vec2::Zero();
  std::optional<double> half;  // half-length along fromto, in the plane
  if (const std::optional<std::string> ft = r.attr(e, "fromto", cls)) {
    if (type != "capsule" && type != "cylinder")
      r.fail(e, fmt::format("is a {} given by fromto; only capsules and cylinders take fromto here.", type));
    const std::vector<double> f = r.numbers(e, "fromto", cls, 6, {});
    if (!zero(f[2]) || !zero(f[5])) r.fail(e, "has fromto off the plane z = 0; the arm lies in that plane.");
    pos = Vec2(0.5 * (f[0] + f[3]), 0.5 * (f[1] + f[4]));
    half = 0.5 * std::hypot(f[3] - f[0], f[4] - f[1]);
    if (!(*half > 0)) r.fail(e, "has fromto of zero length.");
  } else {
    const std::vector<double> p = r.numbers(e, "pos", cls, 3, {0, 0, 0});
    if (!zero(p[2])) r.fail(e, fmt::format("has pos z = {}; the arm lies in the plane z = 0.", p[2]));
    pos = Vec2(p[0], p[1]);
  }
  // A turn about z leaves the inertia about z of every shape here as it is (a capsule or cylinder
  // along z, or in the plane along fromto, which overrides the orientation; a box or ellipsoid).
  if (!r.attr(e, "fromto", cls)) z_rotation(r, e, cls, orientation);
  constexpr double pi = std::numbers::pi;
  // Volume, and the inertia about z per unit density: of the whole geom, and for a capsule of its
  // cylinder and of its two hemispheres, which MuJoCo adds at their centres of mass.
  double volume = 0, izz_per_density = 0;
  if (type == "sphere") {
    need(1);
    const double rr = size[0];
    volume = 4.0 / 3 * pi * rr * rr * rr;
    izz_per_density = volume * 2 * rr * rr / 5;
  } else if (type == "capsule" || type == "cylinder") {
    need(half ? 1 : 2);
    const double rr = size[0], H = 2 * (half ? *half : size[1]);
    const double vc = pi * rr * rr * H, vs = type == "capsule" ? 4.0 / 3 * pi * rr * rr * rr : 0.0;
    volume = vc + vs;
    if (half)  // the axis in the plane: z is perpendicular to it
      izz_per_density = vc * (3 * rr * rr + H * H) / 12 + vs * (2 * rr * rr / 5 + H * H / 4 + 3 * H * rr / 8);
    else  // the axis along z
      izz_per_density = vc * rr * rr / 2 + vs * 2 * rr * rr / 5;
  } else if (type == "box") {
    need(3);
    volume = 8 * size[0] * size[1] * size[2];
    izz_per_density = volume * (size[0] * size[0] + size[1] * size[1]) / 3;
  } else if (type == "ellipsoid") {
    need(3);
    volume = 4.0 / 3 * pi * size[0] * size[1] * size[2];
    izz_per_density = volume * (size[0] * size[0] + size[1] * size[1]) / 5;
  } else {
    r.fail(e, fmt::format("is a {} geom; its inertia is not supported: give the body an <inertial>.", type));
  }
  double density = r.number(e, "density", cls, 1000);
  if (r.attr(e, "mass", cls)) density = r.number(e, "mass", cls, 0) / volume;
  if (!(density >= 0)) r.fail(e, fmt::format("has a negative mass or density ({} kg/m^3).", density));
  if (density == 0) return;
  sums.add(density * volume, pos, density * izz_per_density);
}

}  // namespace

MjcfArm from_mjcf(const std::string& text, const std::string& source) {
  pugi::xml_document doc;
  const pugi::xml_parse_result parsed = doc.load_string(text.c_str());
  if (!parsed)
    throw InputError(fmt::format(
        "Invalid MJCF: {}:{}: {} (not well-formed XML).", source,
        1 + std::count(text.begin(), text.begin() + std::min<std::size_t>(parsed.offset, text.size()), '\n'),
        parsed.description()));
  Reader r(text, source);
  const pugi::xml_node root = doc.child("mujoco");
  if (!root) throw InputError(fmt::format("Invalid MJCF: {}: the root element is not <mujoco>.", source));
  MjcfArm arm;
  std::set<std::string> ignored;

  std::string inertia_from_geoms = "auto";  // MuJoCo's default: from the geoms of a body without <inertial>
  std::array<int, 2> inertia_groups{0, 5};  // inertiagrouprange
  Orientation orientation;
  for (const pugi::xml_node& e : root.children()) {
    const std::string kind = e.name();
    if (kind == "compiler") {
      const std::string angle = e.attribute("angle") ? e.attribute("angle").value() : "degree";
      if (angle != "degree" && angle != "radian")
        r.fail(e, fmt::format("has angle=\"{}\"; it is degree or radian.", angle));
      orientation.degrees = angle == "degree";
      if (e.attribute("eulerseq")) {
        orientation.eulerseq = e.attribute("eulerseq").value();
        if (orientation.eulerseq.size() != 3 || orientation.eulerseq.find_first_not_of("xyzXYZ") != std::string::npos)
          r.fail(e, fmt::format("has eulerseq=\"{}\"; it is three of x, y, z, X, Y, Z.", orientation.eulerseq));
      }
      if (e.attribute("inertiafromgeom")) inertia_from_geoms = e.attribute("inertiafromgeom").value();
      if (inertia_from_geoms != "auto" && inertia_from_geoms != "true" && inertia_from_geoms != "false")
        r.fail(e, fmt::format("has inertiafromgeom=\"{}\"; it is auto, true or false.", inertia_from_geoms));
      const std::vector<double> g = r.numbers(e, "inertiagrouprange", "", 2, {0, 5});
      inertia_groups = {static_cast<int>(g[0]), static_cast<int>(g[1])};
      if (e.attribute("coordinate") && std::string(e.attribute("coordinate").value()) != "local")
        r.fail(e, "has coordinate=\"global\"; only local coordinates are supported.");
    } else if (kind == "default") {
      r.read_defaults(e, "");
    } else if (kind == "option") {
      const std::vector<double> g = r.numbers(e, "gravity", "", 3, {0, 0, -9.81});
      if (!zero(g[0]) || !zero(g[1]))
        r.fail(e, fmt::format("has gravity ({}, {}, {}) in the arm's plane; it would act on the arm, which mskstab "
                              "models without gravity.",
                              g[0], g[1], g[2]));
      ignored.insert("<option> (solver settings; gravity along z exerts no torque about the z hinges)");
    } else if (kind == "equality") {
      r.fail(e, "constrains the arm; equality constraints are not supported.");
    } else if (kind == "worldbody" || kind == "tendon" || kind == "actuator") {
    } else {
      ignored.insert("<" + kind + ">");
    }
  }

  // The chain: worldbody, then each body inside the one before.
  std::map<std::string, model::BodyPoint> sites;       // name -> point
  std::map<std::string, model::WrapCircle> cylinders;  // name -> circle (segment set by the tendon)
  Vec2 origin = Vec2::Zero();                          // world position of joint 1
  // Per body 1..n (index i - 1): its frame's turn about z in its parent, and the direction of the
  // next joint in its frame (mskstab's link i has its x axis that way; 0 for the last link).
  std::vector<double> turn, along;
  const auto read_planar = [&](const pugi::xml_node& e, const char* key, const std::string& cls) {
    const std::vector<double> p = r.numbers(e, key, cls, 3, {0, 0, 0});
    if (!zero(p[2])) r.fail(e, fmt::format("has {} z = {}; the arm lies in the plane z = 0.", key, p[2]));
    return Vec2(p[0], p[1]);
  };
  // Sites and geoms of body `b` (0 = base) with class `cls`.
  const auto read_parts = [&](const pugi::xml_node& body, int b, const std::string& cls) {
    for (const pugi::xml_node& e : body.children()) {
      const std::string kind = e.name();
      if (kind == "site") {
        if (!e.attribute("name")) continue;  // a site no tendon can name; a site's own orientation moves no point
        sites[e.attribute("name").value()] = {b, read_planar(e, "pos", cls)};
      } else if (kind == "geom") {
        const std::string type = r.attr(e, "type", cls).value_or("sphere");
        if (type == "cylinder" && e.attribute("name")) {
          if (e.attribute("fromto")) r.fail(e, "is a cylinder given by fromto; a wrapping cylinder lies along z.");
          z_rotation(r, e, cls, orientation);  // along z, turned about z or not
          const std::vector<double> size = r.numbers(e, "size", cls, 2, {0, 0});
          cylinders[e.attribute("name").value()] = {0, b, read_planar(e, "pos", cls), size[0], std::nullopt};
        } else {
          ignored.insert("geoms' contact and visual properties (their mass counts where inertia comes from geoms)");
        }
      } else if (kind == "light" || kind == "camera") {
        ignored.insert("<" + kind + ">");
      }
    }
  };
  const pugi::xml_node world = root.child("worldbody");
  if (!world) throw InputError(fmt::format("Invalid MJCF: {}: there is no <worldbody>.", source));
  read_parts(world, 0, "");
  pugi::xml_node parent = world;
  std::string cls;
  for (int i = 1;; ++i) {
    std::vector<pugi::xml_node> bodies;
    for (const pugi::xml_node& e : parent.children("body")) bodies.push_back(e);
    if (bodies.empty()) break;
    if (bodies.size() > 1)
      r.fail(bodies[1], "is a second child of its parent; the arm is one chain, without branches.");
    const pugi::xml_node body = bodies[0];
    if (body.attribute("childclass")) cls = body.attribute("childclass").value();
    turn.push_back(z_rotation(r, body, "", orientation));
    if (body.child("freejoint")) r.fail(body.child("freejoint"), "frees the body; the arm is a chain of hinges.");
    std::vector<pugi::xml_node> joints;
    for (const pugi::xml_node& j : body.children("joint")) joints.push_back(j);
    if (joints.size() != 1)
      r.fail(body, fmt::format("has {} joints; each body of the arm turns about one hinge.", joints.size()));
    const pugi::xml_node j = joints[0];
    const std::string type = r.attr(j, "type", cls).value_or("hinge");
    if (type != "hinge") r.fail(j, fmt::format("is a {} joint; the arm's joints are hinges about z.", type));
    const std::vector<double> axis = r.numbers(j, "axis", cls, 3, {0, 0, 1});
    if (!(zero(axis[0]) && zero(axis[1]) && axis[2] > 0))
      r.fail(j, fmt::format("turns about ({}, {}, {}); the arm's hinges turn about +z.", axis[0], axis[1], axis[2]));
    const std::vector<double> jpos = r.numbers(j, "pos", cls, 3, {0, 0, 0});
    if (!(zero(jpos[0]) && zero(jpos[1]) && zero(jpos[2])))
      r.fail(j, "is not at its body's origin; put the body's frame at the joint.");
    for (const char* k : {"stiffness", "armature", "frictionloss"})
      if (r.number(j, k, cls, 0) != 0)
        r.fail(j, fmt::format("has {}; it would change the arm's dynamics and is not supported.", k));
    if (r.attr(j, "range", cls) || r.attr(j, "limited", cls)) ignored.insert("joint limits (range, limited)");
    const Vec2 pos = read_planar(body, "pos", cls);
    if (i == 1) {
      origin = pos;
    } else {
      if (!(pos.norm() > kPlanarTol))
        r.fail(body, "lies at its parent's joint; a link from one joint to the next has a length.");
      arm.chain.links.back().length = pos.norm();
      along.back() = std::atan2(pos[1], pos[0]);  // mskstab's link frame: x towards this joint
    }
    along.push_back(0);  // the last link's: its body's own x axis
    const pugi::xml_node in = body.child("inertial");
    model::Link l;
    if (inertia_from_geoms == "true" || (inertia_from_geoms == "auto" && !in)) {
      GeomSums sums;
      for (const pugi::xml_node& g : body.children("geom"))
        add_geom_inertia(r, g, cls, inertia_groups, orientation, sums);
      if (!(sums.mass > 0))
        r.fail(body, in ? "has no geom with mass, and the compiler takes its inertia from geoms (inertiafromgeom)."
                        : "has no <inertial> and no geom with mass.");
      l.mass = sums.mass;
      l.com = sums.moment / sums.mass;
      l.inertia = sums.inertia - sums.mass * l.com.squaredNorm();  // about the centre of mass
    } else {
      if (!in) r.fail(body, "has no <inertial>, and the compiler has inertiafromgeom=\"false\".");
      z_rotation(r, in, "", orientation);  // a turn about z keeps the inertia about z
      l.mass = r.number(in, "mass", "", 0);
      l.com = read_planar(in, "pos", "");
      if (in.attribute("diaginertia"))
        l.inertia = r.numbers(in, "diaginertia", "", 3, {})[2];
      else if (in.attribute("fullinertia"))
        l.inertia = r.numbers(in, "fullinertia", "", 6, {})[2];
      else
        r.fail(in, "has neither diaginertia nor fullinertia.");
    }
    l.viscosity = r.number(j, "damping", cls, 0);
    l.length = 0;  // set by the next body, or by the end point
    arm.chain.links.push_back(l);
    read_parts(body, i, cls);
    parent = body;
  }
  if (arm.chain.links.empty()) r.fail(world, "has no body with a joint; there is no arm.");
  const int n = arm.chain.joints();
  // MuJoCo's body frames to mskstab's link frames: body i's points turned by -along_i; the joint
  // angles theta_i = qpos_i + turn_i + along_i - along_{i-1} (along_0 = 0).
  const auto to_link = [&](int body, const Vec2& p) -> Vec2 {
    if (body == 0) return p;
    const double a = -along[std::size_t(body - 1)];
    return Vec2(std::cos(a) * p[0] - std::sin(a) * p[1], std::sin(a) * p[0] + std::cos(a) * p[1]);
  };
  bool offset = false;
  for (int i = 0; i < n; ++i) {
    const double o = turn[std::size_t(i)] + along[std::size_t(i)] - (i > 0 ? along[std::size_t(i - 1)] : 0.0);
    arm.joint_offsets.push_back(o);
    offset = offset || o != 0;
    if (along[std::size_t(i)] != 0)
      arm.chain.links[std::size_t(i)].com = to_link(i + 1, arm.chain.links[std::size_t(i)].com);
  }
  for (auto& [name, site] : sites) site.point = to_link(site.body, site.point);
  for (auto& [name, c] : cylinders) c.centre = to_link(c.body, c.centre);
  if (offset)
    ignored.insert(fmt::format(
        "joint angles: mskstab's theta_i = qpos_i + [{:.6g}] rad (a body's frame turned about z, or the next joint off "
        "its x axis: mskstab's link frames have x along the link)",
        fmt::join(arm.joint_offsets, ", ")));
  // The last link's length: to its site "end_point" if there is one, else to its farthest site.
  double tip = 0;
  for (const auto& [name, s] : sites)
    if (s.body == n) tip = std::max(tip, s.point[0]);
  if (const auto e = sites.find("end_point"); e != sites.end() && e->second.body == n) {
    tip = e->second.point.norm();
    arm.chain.end_point = e->second;
  } else {
    ignored.insert(
        "the end point: the last link's farthest site along its x axis, or 0.1 m along it without one (no site "
        "\"end_point\")");
  }
  arm.chain.links.back().length = tip > 0 ? tip : 0.1;
  // Base sites are in the world frame: mskstab's base frame sits at joint 1.
  for (auto& [name, s] : sites)
    if (s.body == 0) s.point -= origin;
  for (auto& [name, c] : cylinders)
    if (c.body == 0) c.centre -= origin;

  // The muscles: the tendons an actuator drives.
  std::map<std::string, pugi::xml_node> tendons;
  for (const pugi::xml_node& e : root.child("tendon").children()) {
    const std::string kind = e.name();
    if (kind == "fixed") r.fail(e, "is a fixed tendon; the arm's muscles are spatial tendons.");
    if (kind == "spatial") tendons[e.attribute("name").value()] = e;
  }
  for (const pugi::xml_node& a : root.child("actuator").children()) {
    const std::string kind = a.name();
    if (!a.attribute("tendon"))
      r.fail(a, "drives no tendon; the arm is driven by its muscles, each a tendon with an actuator.");
    if (kind == "muscle")
      ignored.insert("muscle actuators' force-length-velocity models (mskstab's muscles are ideal tension sources)");
    const std::string name = a.attribute("tendon").value();
    const auto t = tendons.find(name);
    if (t == tendons.end()) r.fail(a, fmt::format("drives the tendon \"{}\", which is not a spatial tendon.", name));
    model::MusclePath path;
    for (const pugi::xml_node& e : t->second.children()) {
      const std::string ek = e.name();
      if (ek == "site") {
        const auto s = sites.find(e.attribute("site").value());
        if (s == sites.end())
          r.fail(e, fmt::format("names the site \"{}\", which is not on the arm.", e.attribute("site").value()));
        path.points.push_back(s->second);
      } else if (ek == "geom") {
        const auto c = cylinders.find(e.attribute("geom").value());
        if (c == cylinders.end())
          r.fail(e, fmt::format("wraps over \"{}\", which is not a named cylinder of the arm.",
                                e.attribute("geom").value()));
        if (path.points.empty()) r.fail(e, "comes before the tendon's first site.");
        model::WrapCircle w = c->second;
        w.segment = path.points.size();  // from the last point so far, numbered from 1
        if (e.attribute("sidesite")) {
          const auto s = sites.find(e.attribute("sidesite").value());
          if (s == sites.end() || s->second.body != w.body)
            r.fail(e, "names a side site that is not on the cylinder's body.");
          w.side = s->second.point;
        }
        path.wraps.push_back(w);
      } else {
        r.fail(e, "is not a site or a cylinder; pulleys and other tendon elements are not supported.");
      }
    }
    if (path.points.size() < 2) r.fail(t->second, "has fewer than two sites.");
    // mskstab runs a path from its proximal to its distal end.
    if (path.points.front().body > path.points.back().body) {
      std::reverse(path.points.begin(), path.points.end());
      for (model::WrapCircle& w : path.wraps) w.segment = path.points.size() - w.segment;
    }
    arm.muscles.push_back(path);
    arm.muscle_names.push_back(name);
    tendons.erase(t);
  }
  for (const auto& [name, t] : tendons) ignored.insert(fmt::format("the tendon \"{}\" (no actuator drives it)", name));
  arm.notes.assign(ignored.begin(), ignored.end());
  within("mjcf", [&] { model::validate(arm.chain, arm.muscles); });
  return arm;
}

MjcfArm read_mjcf(const std::filesystem::path& file) {
  std::ifstream in(file);
  if (!in) throw InputError(fmt::format("Invalid MJCF: {} cannot be read.", file.string()));
  std::stringstream text;
  text << in.rdbuf();
  return from_mjcf(text.str(), file.string());
}

}  // namespace mskstab::io
