#include "mskstab/io/mjcf.hpp"

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <random>

#include <unistd.h>

#include <fmt/format.h>
#include <mujoco/mujoco.h>

#include "helpers.hpp"
#include "mskstab/model/arm.hpp"
#include "mskstab/model/muscles.hpp"

namespace mskstab::io {
namespace {

namespace fs = std::filesystem;
using model::BodyPoint;
using model::Chain;
using model::MusclePath;
using model::VecX;

// The paper's arm (Table I) and its six muscles (the spec's attachment table).
Chain paper_chain() {
  const model::ArmParameters a;
  Chain c;
  c.links = {{a.L1, a.m1, Vec2(a.lc1, 0), a.I1, a.D1}, {a.L2, a.m2, Vec2(a.lc2, 0), a.I2, a.D2}};
  return c;
}
std::vector<MusclePath> paper_paths() {
  std::vector<MusclePath> out;
  for (const model::MuscleAttachment& m : model::default_attachments(model::ArmParameters{}))
    out.push_back({{{static_cast<int>(m.origin_body), m.origin}, {static_cast<int>(m.insertion_body), m.insertion}}});
  return out;
}

// A seeded random arm: n links, m muscles with up to three via points each.
std::pair<Chain, std::vector<MusclePath>> random_arm(int n, int m, unsigned seed, bool wraps = false) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> len(0.15, 0.4), mass(0.3, 2.0), side(0.02, 0.05), unit(0, 1);
  Chain c;
  for (int i = 0; i < n; ++i) {
    const double L = len(rng), mi = mass(rng);
    c.links.push_back({L, mi, Vec2(L * unit(rng), side(rng) - 0.035), mi * L * L / 12 * (0.5 + unit(rng)), unit(rng)});
  }
  const auto point_on = [&](int body) {
    const double along = body == 0 ? -0.05 + 0.1 * unit(rng) : c.links[body - 1].length * unit(rng);
    return BodyPoint{body, Vec2(along, unit(rng) < 0.5 ? side(rng) : -side(rng))};
  };
  std::vector<MusclePath> muscles;
  for (int k = 0; k < m; ++k) {
    const int origin = std::uniform_int_distribution<int>(0, n - 1)(rng);
    const int insertion = std::uniform_int_distribution<int>(origin + 1, n)(rng);
    std::vector<int> bodies;
    for (int v = std::uniform_int_distribution<int>(0, 3)(rng); v > 0; --v)
      bodies.push_back(std::uniform_int_distribution<int>(origin, insertion)(rng));
    std::sort(bodies.begin(), bodies.end());
    MusclePath p;
    p.points.push_back(point_on(origin));
    for (int b : bodies) p.points.push_back(point_on(b));
    p.points.push_back(point_on(insertion));
    // With `wraps`, every other muscle wraps over a circle at the distal joint of a segment that
    // spans one (on the segment's proximal body), half of them with a side point.
    if (wraps && k % 2 == 0)
      for (std::size_t s = 0; s + 1 < p.points.size(); ++s) {
        const int b0 = p.points[s].body, b1 = p.points[s + 1].body;
        if (b1 == b0 || b0 == 0) continue;
        const double L = c.links[b0 - 1].length;
        model::WrapCircle w{s, b0, Vec2(L, 0), 0.005 + 0.015 * unit(rng), std::nullopt};
        if (unit(rng) < 0.5) w.side = Vec2(L, unit(rng) < 0.5 ? 0.06 : -0.06);
        p.wraps.push_back(w);
        break;
      }
    muscles.push_back(p);
  }
  return {c, muscles};
}

struct MujocoModel {
  std::unique_ptr<mjModel, void (*)(mjModel*)> m{nullptr, mj_deleteModel};
  std::unique_ptr<mjData, void (*)(mjData*)> d{nullptr, mj_deleteData};
};

MujocoModel load(const std::string& xml, const std::string& name) {
  const fs::path file = fs::temp_directory_path() / fmt::format("mskstab-test-mjcf-{}-{}.xml", ::getpid(), name);
  std::ofstream(file) << xml;
  char error[1000] = "";
  MujocoModel out;
  out.m.reset(mj_loadXML(file.c_str(), nullptr, error, sizeof error));
  fs::remove(file);
  if (!out.m) throw std::runtime_error(std::string("MuJoCo refused the model: ") + error + "\n" + xml);
  out.d.reset(mj_makeData(out.m.get()));
  return out;
}

// The largest differences between mskstab and MuJoCo at `configurations` seeded configurations:
// tendon lengths q, moments (ten_J = dq/dtheta = -W^T) and the mass matrix (mj_fullM).
struct Differences {
  double q = 0, W = 0, M = 0, x = 0;
  int wrapped = 0, unwrapped = 0;  // (configuration, circle) pairs where the path wraps, and not
};
Differences compare(const Chain& chain, const std::vector<MusclePath>& muscles, const std::string& name,
                    int configurations = 20) {
  const MujocoModel mj = load(to_mjcf(chain, muscles, name), name);
  const int n = chain.joints(), m = static_cast<int>(muscles.size());
  EXPECT_EQ(mj.m->nq, n);
  EXPECT_EQ(mj.m->nv, n);
  EXPECT_EQ(mj.m->ntendon, m);
  EXPECT_EQ(mj.m->nu, m);
  std::mt19937 rng(17);
  std::uniform_real_distribution<double> angle(-1.5, 1.5);
  Differences d;
  std::vector<mjtNum> full(static_cast<std::size_t>(n) * n);
  const int tip = mj_name2id(mj.m.get(), mjOBJ_SITE, "end_point");
  for (int c = 0; c < configurations; ++c) {
    VecX<double> th(n);
    for (int i = 0; i < n; ++i) th[i] = mj.d->qpos[i] = angle(rng);
    mj_forward(mj.m.get(), mj.d.get());
    mj_fullM(mj.m.get(), full.data(), mj.d->qM);
    const model::Frames<double> f = model::frames(chain, th);
    const model::MusclePathsKinematics<double> k = model::muscle_paths_kinematics(muscles, f);
    const model::MatX<double> M = model::mass_matrix(chain, f);
    for (int i = 0; i < m; ++i) {
      const int wraps = model::path_kinematics(muscles[i], f).wrapped;
      d.wrapped += wraps;
      d.unwrapped += static_cast<int>(muscles[i].wraps.size()) - wraps;
      d.q = std::max(d.q, std::abs(mj.d->ten_length[i] - k.q[i]));
      for (int l = 0; l < n; ++l) d.W = std::max(d.W, std::abs(mj.d->ten_J[i * n + l] + k.W(l, i)));
    }
    for (int r = 0; r < n; ++r)
      for (int s = 0; s < n; ++s) d.M = std::max(d.M, std::abs(full[r * n + s] - M(r, s)));
    const Vec2 x = model::end_point(chain, f);
    d.x = std::max(d.x, std::hypot(mj.d->site_xpos[3 * tip] - x[0], mj.d->site_xpos[3 * tip + 1] - x[1]));
  }
  return d;
}

// The paper's arm in MuJoCo: the same muscle lengths, moments, mass matrix and end point.
TEST(Mjcf, ThePapersArmIsMujocosArm) {
  const Differences d = compare(paper_chain(), paper_paths(), "paper");
  EXPECT_LT(d.q, 1e-12);
  EXPECT_LT(d.W, 1e-12);
  EXPECT_LT(d.M, 1e-12);
  EXPECT_LT(d.x, 1e-12);
  std::printf("paper arm vs MuJoCo %s: |dq| %.2g m, |dW| %.2g m, |dM| %.2g kg m^2, |dx| %.2g m\n", mj_versionString(),
              d.q, d.W, d.M, d.x);
}

// Random chains of 2 to 5 links with via points, 20 configurations each: to 1e-10.
TEST(Mjcf, RandomArmsWithViaPointsAreMujocos) {
  Differences worst;
  for (int n = 2; n <= 5; ++n)
    for (int m : {n + 1, 2 * n + 2}) {
      const auto [chain, muscles] = random_arm(n, m, 31 * n + m);
      const Differences d = compare(chain, muscles, fmt::format("random{}x{}", n, m));
      worst.q = std::max(worst.q, d.q), worst.W = std::max(worst.W, d.W);
      worst.M = std::max(worst.M, d.M), worst.x = std::max(worst.x, d.x);
    }
  EXPECT_LT(worst.q, 1e-10);
  EXPECT_LT(worst.W, 1e-10);
  EXPECT_LT(worst.M, 1e-10);
  EXPECT_LT(worst.x, 1e-10);
  std::printf("random arms (n = 2..5, via points) vs MuJoCo: |dq| %.2g, |dW| %.2g, |dM| %.2g, |dx| %.2g\n", worst.q,
              worst.W, worst.M, worst.x);
}

// Wrapping circles at the joints, with and without side sites, on random arms: MuJoCo's wrap and
// mskstab's agree in length and moment wherever either wraps (both decide the same way); the
// configurations reach both states.
TEST(Mjcf, WrappingCirclesAreMujocos) {
  Differences worst;
  int tried = 0;
  for (int n = 2; n <= 4; ++n)
    for (int m : {n + 2, 2 * n + 4}) {
      const auto [chain, muscles] = random_arm(n, m, 97 * n + m, true);
      try {  // only the arms whose points lie outside their circles at theta = 0
        model::validate(chain, muscles);
      } catch (const InputError&) { continue; }
      ++tried;
      const Differences d = compare(chain, muscles, fmt::format("wrap{}x{}", n, m), 50);
      worst.q = std::max(worst.q, d.q), worst.W = std::max(worst.W, d.W);
      worst.M = std::max(worst.M, d.M), worst.x = std::max(worst.x, d.x);
      worst.wrapped += d.wrapped, worst.unwrapped += d.unwrapped;
    }
  EXPECT_GE(tried, 4);
  EXPECT_GT(worst.wrapped, 50);
  EXPECT_GT(worst.unwrapped, 50);
  EXPECT_LT(worst.q, 1e-10);
  EXPECT_LT(worst.W, 1e-10);
  std::printf(
      "random arms with wrapping circles vs MuJoCo (%d arms, %d wrapped and %d straight circle states): |dq| %.2g, "
      "|dW| %.2g, |dM| %.2g\n",
      tried, worst.wrapped, worst.unwrapped, worst.q, worst.W, worst.M);
}

// What the writer writes is validated first: an invalid chain is refused with the field.
TEST(Mjcf, AnInvalidChainIsRefused) {
  Chain c = paper_chain();
  c.links[0].length = -1;
  test::ExpectInputError([&] { to_mjcf(c, paper_paths()); }, {"links[1].length = -1 m"});
}

}  // namespace
}  // namespace mskstab::io
