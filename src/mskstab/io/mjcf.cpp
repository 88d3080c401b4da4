#include "mskstab/io/mjcf.hpp"

#include <sstream>

#include <fmt/format.h>
#include <pugixml.hpp>

namespace mskstab::io {

namespace {

// Numbers as the shortest text that reads back to the same double.
std::string num(double v) { return fmt::format("{}", v); }
std::string vec3(const Vec2& v) { return fmt::format("{} {} 0", v[0], v[1]); }

std::string site_name(std::size_t muscle, std::size_t point) {
  return fmt::format("muscle{}_point{}", muscle + 1, point + 1);
}

}  // namespace

std::string to_mjcf(const model::Chain& chain, const std::vector<model::MusclePath>& muscles, const std::string& name) {
  model::validate(chain, muscles);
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
    const std::string muscle = fmt::format("muscle{}", k + 1);
    pugi::xml_node t = tendons.append_child("spatial");
    t.append_attribute("name") = muscle.c_str();
    for (std::size_t j = 0; j < muscles[k].points.size(); ++j) {
      const model::BodyPoint& p = muscles[k].points[j];
      pugi::xml_node s = body[p.body].append_child("site");
      s.append_attribute("name") = site_name(k, j).c_str();
      s.append_attribute("pos") = vec3(p.point).c_str();
      t.append_child("site").append_attribute("site") = site_name(k, j).c_str();
      for (std::size_t w = 0; w < muscles[k].wraps.size(); ++w) {
        const model::WrapCircle& c = muscles[k].wraps[w];
        if (c.segment != j) continue;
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

}  // namespace mskstab::io
