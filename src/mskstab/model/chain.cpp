#include "mskstab/model/chain.hpp"

#include <cmath>
#include <optional>
#include <string>

#include <fmt/format.h>

#include "mskstab/error.hpp"
#include "mskstab/model/muscles.hpp"

namespace mskstab::model {

namespace {

bool finite(const Vec2& v) { return std::isfinite(v[0]) && std::isfinite(v[1]); }

// The least distance between two points fixed on bodies over every configuration, where it is
// known in closed form: on one body it is constant; on bodies one joint apart it is
// | |A - p| - |B - p| |, p the joint between them. Else (two or more joints apart) empty.
std::optional<double> least_distance(const Chain& chain, const BodyPoint& a, const BodyPoint& b) {
  if (a.body == b.body) return (a.point - b.point).norm();
  if (std::abs(a.body - b.body) != 1) return std::nullopt;
  const BodyPoint& prox = a.body < b.body ? a : b;
  const BodyPoint& dist = a.body < b.body ? b : a;
  // The joint between them is the origin of the distal body's frame; in the proximal body's frame
  // it is at (L, 0) (joint 1 at the base's origin).
  const Vec2 joint = prox.body == 0 ? Vec2::Zero() : Vec2(chain.links[prox.body - 1].length, 0.0);
  return std::abs((prox.point - joint).norm() - dist.point.norm());
}

}  // namespace

void validate(const Chain& chain, const std::vector<MusclePath>& muscles) {
  const int n = chain.joints();
  require_field(n >= 1 && n <= kMaxJoints, "links", " has {} links; a chain has 1 to {}.", n, kMaxJoints);
  for (int i = 0; i < n; ++i) {
    const Link& l = chain.links[i];
    const std::string at = fmt::format("links[{}]", i + 1);
    require_field(l.length > 0 && l.length <= kMaxLength, at + ".length", " = {} m; it must lie in (0, {}].", l.length,
                  kMaxLength);
    require_field(l.mass >= kMinMass && l.mass <= kMaxMass, at + ".mass", " = {} kg; it must lie in [{}, {}].", l.mass,
                  kMinMass, kMaxMass);
    require_field(l.inertia >= kMinInertia && l.inertia <= kMaxInertia, at + ".inertia",
                  " = {} kg m^2; it must lie in [{}, {}].", l.inertia, kMinInertia, kMaxInertia);
    require_field(l.viscosity >= 0 && l.viscosity <= kMaxViscosity, at + ".viscosity",
                  " = {} N m s/rad; it must lie in [0, {}].", l.viscosity, kMaxViscosity);
    require_field(finite(l.com) && l.com.cwiseAbs().maxCoeff() <= kMaxLength, at + ".com",
                  " = ({}, {}) m; each coordinate must lie in [-{}, {}].", l.com[0], l.com[1], kMaxLength, kMaxLength);
  }
  if (chain.end_point.body >= 0) {
    require_field(chain.end_point.body == n, "end_point.body",
                  " = {}; the end point is a point on the last link, body {}.", chain.end_point.body, n);
    const Vec2& e = chain.end_point.point;
    require_field(finite(e) && e.cwiseAbs().maxCoeff() <= kMaxLength, "end_point.point",
                  " = ({}, {}) m; each coordinate must lie in [-{}, {}].", e[0], e[1], kMaxLength, kMaxLength);
  }

  require_field(!muscles.empty() && muscles.size() <= std::size_t(kMaxMuscles), "muscles",
                " has {} muscles; an arm has 1 to {}.", muscles.size(), kMaxMuscles);
  const JointVector<double> zero = JointVector<double>::Zero(n);
  const Frames<double> f = frames(chain, zero);
  for (std::size_t k = 0; k < muscles.size(); ++k) {
    const std::string at = fmt::format("muscles[{}]", k + 1);
    const std::vector<BodyPoint>& p = muscles[k].points;
    require_field(p.size() >= 2, at + ".points", " has {} point(s); a muscle runs from an origin to an insertion.",
                  p.size());
    for (std::size_t j = 0; j < p.size(); ++j) {
      const std::string pt = fmt::format("{}.points[{}]", at, j + 1);
      require_field(p[j].body >= 0 && p[j].body <= n, pt + ".body", " = {}; bodies are 0 (the base) to {}.", p[j].body,
                    n);
      require_field(finite(p[j].point) && p[j].point.cwiseAbs().maxCoeff() <= kMaxLength, pt + ".point",
                    " = ({}, {}) m; each coordinate must lie in [-{}, {}].", p[j].point[0], p[j].point[1], kMaxLength,
                    kMaxLength);
      if (j > 0) {
        // Proximal to distal: a via point lies on a body of the muscle's span [origin, insertion].
        require_field(p[j].body >= p[j - 1].body, pt + ".body",
                      " = {} lies before the body {} of the point ahead of it; a muscle's points run from its origin's "
                      "body to its insertion's.",
                      p[j].body, p[j - 1].body);
        const std::optional<double> least = least_distance(chain, p[j - 1], p[j]);
        const double len = least ? *least : (f.position(p[j]) - f.position(p[j - 1])).norm();
        require_field(len > kMinSegment, pt + ".point",
                      " comes within {:.3g} m of the point before it{}; a segment needs a length.", len,
                      least ? "" : " at theta = 0");
      }
    }
    require_field(p.back().body > p.front().body, at + ".points",
                  ": origin and insertion lie on body {}; a muscle must span at least one joint.", p.front().body);
    const std::vector<WrapCircle>& wraps = muscles[k].wraps;
    for (std::size_t j = 0; j < wraps.size(); ++j) {
      const WrapCircle& w = wraps[j];
      const std::string wt = fmt::format("{}.wraps[{}]", at, j + 1);
      require_field(w.segment >= 1 && w.segment < p.size(), wt + ".segment",
                    " = {}; the muscle's segments are 1 to {}.", w.segment, p.size() - 1);
      for (std::size_t i = 0; i < j; ++i)
        require_field(wraps[i].segment != w.segment, wt + ".segment",
                      " = {} has a wrapping circle already (wraps[{}]).", w.segment, i + 1);
      const int lo = p[w.segment - 1].body, hi = p[w.segment].body;
      require_field(w.body >= lo && w.body <= hi, wt + ".body",
                    " = {}; the circle lies on a body of its segment's span, {} to {}.", w.body, lo, hi);
      require_field(w.radius > 0 && w.radius <= kMaxLength, wt + ".radius", " = {} m; it must lie in (0, {}].",
                    w.radius, kMaxLength);
      require_field(finite(w.centre) && w.centre.cwiseAbs().maxCoeff() <= kMaxLength, wt + ".centre",
                    " = ({}, {}) m; each coordinate must lie in [-{}, {}].", w.centre[0], w.centre[1], kMaxLength,
                    kMaxLength);
      if (w.side) {
        const Vec2& sp = *w.side;
        require_field(finite(sp) && sp.cwiseAbs().maxCoeff() <= kMaxLength, wt + ".side",
                      " = ({}, {}) m; each coordinate must lie in [-{}, {}].", sp[0], sp[1], kMaxLength, kMaxLength);
        require_field((sp - w.centre).norm() > w.radius, wt + ".side",
                      " = ({}, {}) m is {:.3g} m from the centre, inside the circle of radius {} m; a side point lies "
                      "outside it.",
                      sp[0], sp[1], (sp - w.centre).norm(), w.radius);
      }
      const BodyPoint centre{w.body, w.centre};
      for (std::size_t e : {w.segment - 1, w.segment}) {
        const std::optional<double> least = least_distance(chain, p[e], centre);
        const double d = least ? *least : (f.position(p[e]) - f.position(centre)).norm();
        require_field(d > w.radius, fmt::format("{}.points[{}]", at, e + 1),
                      " comes within {:.3g} m of the centre of the wrapping circle wraps[{}] (radius {} m){}; a "
                      "muscle's points lie outside its circles.",
                      d, j + 1, w.radius, least ? "" : " at theta = 0");
      }
    }
  }
}

void require_paths_sound(const Chain& chain, const std::vector<MusclePath>& muscles, const JointVector<double>& theta,
                         const std::string& where) {
  const Frames<double> f = frames(chain, theta);
  for (std::size_t k = 0; k < muscles.size(); ++k) {
    const std::vector<BodyPoint>& p = muscles[k].points;
    for (std::size_t j = 1; j < p.size(); ++j) {
      const double len = (f.position(p[j]) - f.position(p[j - 1])).norm();
      require_field(len > kMinSegment, fmt::format("muscles[{}].points[{}]", k + 1, j + 1),
                    " comes within {:.3g} m of the point before it {}; a segment needs a length.", len, where);
    }
    for (std::size_t i = 0; i < muscles[k].wraps.size(); ++i) {
      const WrapCircle& w = muscles[k].wraps[i];
      const V2<double> centre = f.position(BodyPoint{w.body, w.centre});
      for (std::size_t e : {w.segment - 1, w.segment}) {
        const double d = (f.position(p[e]) - centre).norm();
        require_field(d > w.radius, fmt::format("muscles[{}].points[{}]", k + 1, e + 1),
                      " comes within {:.3g} m of the centre of the wrapping circle wraps[{}] (radius {} m) {}; a "
                      "muscle's points lie outside its circles.",
                      d, i + 1, w.radius, where);
      }
    }
  }
}

Chain chain_of(const ArmParameters& a) {
  Chain c;
  c.links = {{a.L1, a.m1, Vec2(a.lc1, 0), a.I1, a.D1}, {a.L2, a.m2, Vec2(a.lc2, 0), a.I2, a.D2}};
  return c;
}

std::vector<MusclePath> muscle_paths_of(const MuscleArrangement& muscles) {
  require(muscles.attachments.has_value(),
          "Invalid muscles: the arrangement \"{}\" has no attachment points (the paper's printed q5 is not a path "
          "between two points); choose muscles.arrangement = \"default\" or \"custom\".",
          muscles.name);
  std::vector<MusclePath> out;
  for (const MuscleAttachment& m : *muscles.attachments)
    out.push_back(
        {{{static_cast<int>(m.origin_body), m.origin}, {static_cast<int>(m.insertion_body), m.insertion}}, {}});
  return out;
}

JointMatrix<double> damping_matrix(const Chain& chain) {
  JointVector<double> d(chain.joints());
  for (int i = 0; i < chain.joints(); ++i) d[i] = chain.links[i].viscosity;
  return d.asDiagonal();
}

}  // namespace mskstab::model
