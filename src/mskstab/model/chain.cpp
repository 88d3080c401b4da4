#include "mskstab/model/chain.hpp"

#include <cmath>
#include <string>

#include <fmt/format.h>

#include "mskstab/error.hpp"
#include "mskstab/model/arm.hpp"

namespace mskstab::model {

namespace {

bool finite(const Vec2& v) { return std::isfinite(v[0]) && std::isfinite(v[1]); }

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
  if (chain.end_point.body >= 0)
    require_field(chain.end_point.body == n && finite(chain.end_point.point), "end_point.body",
                  " = {}; the end point is a point on the last link, body {}.", chain.end_point.body, n);

  const VecX<double> zero = VecX<double>::Zero(n);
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
        const double len = (f.position(p[j]) - f.position(p[j - 1])).norm();
        require_field(len > 1e-9, pt + ".point",
                      " is {:.3g} m from the point ahead of it at theta = 0; a segment needs a length.", len);
      }
    }
    require_field(p.back().body > p.front().body, at + ".points",
                  ": origin and insertion lie on body {}; a muscle must span at least one joint.", p.front().body);
    const std::vector<WrapCircle>& wraps = muscles[k].wraps;
    for (std::size_t j = 0; j < wraps.size(); ++j) {
      const WrapCircle& w = wraps[j];
      const std::string wt = fmt::format("{}.wraps[{}]", at, j + 1);
      require_field(w.segment + 1 < p.size(), wt + ".segment", " = {}; the muscle's segments are 0 to {}.", w.segment,
                    p.size() - 2);
      for (std::size_t i = 0; i < j; ++i)
        require_field(wraps[i].segment != w.segment, wt + ".segment", " = {} has a wrapping circle already ({}[{}]).",
                      w.segment, at + ".wraps", i + 1);
      const int lo = p[w.segment].body, hi = p[w.segment + 1].body;
      require_field(w.body >= lo && w.body <= hi, wt + ".body",
                    " = {}; the circle lies on a body of its segment's span, {} to {}.", w.body, lo, hi);
      require_field(w.radius > 0 && w.radius <= kMaxLength, wt + ".radius", " = {} m; it must lie in (0, {}].",
                    w.radius, kMaxLength);
      require_field(finite(w.centre) && w.centre.cwiseAbs().maxCoeff() <= kMaxLength, wt + ".centre",
                    " = ({}, {}) m; each coordinate must lie in [-{}, {}].", w.centre[0], w.centre[1], kMaxLength,
                    kMaxLength);
      if (w.side)
        require_field(finite(*w.side) && (*w.side - w.centre).norm() > w.radius, wt + ".side",
                      " = ({}, {}) m lies inside the circle; a side point lies outside it.", (*w.side)[0],
                      (*w.side)[1]);
      const Vec2 c = f.position({w.body, w.centre});
      for (std::size_t e : {w.segment, w.segment + 1})
        require_field((f.position(p[e]) - c).norm() > w.radius, fmt::format("{}.points[{}]", at, e + 1),
                      " lies inside the wrapping circle {} at theta = 0; a muscle's points lie outside its circles.",
                      wt);
    }
  }
}

MatX<double> damping_matrix(const Chain& chain) {
  VecX<double> d(chain.joints());
  for (int i = 0; i < chain.joints(); ++i) d[i] = chain.links[i].viscosity;
  return d.asDiagonal();
}

}  // namespace mskstab::model
