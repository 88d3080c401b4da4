#include "mskstab/io/mjcf.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <numbers>
#include <random>
#include <sstream>

#include <unistd.h>

#include <fmt/format.h>
#include <mujoco/mujoco.h>
#include <pugixml.hpp>

#include "helpers.hpp"
#include "mskstab/io/config.hpp"
#include "mskstab/model/arm_model.hpp"
#include "mskstab/model/planar_arm.hpp"

namespace mskstab::io {
namespace {

namespace fs = std::filesystem;
using model::BodyPoint;
using model::Chain;
using model::MusclePath;
using model::VecX;

// The paper's arm (Table I) and its six muscles (docs/model.md's attachment table).
Chain paper_chain() { return model::chain_of(model::ArmParameters{}); }
std::vector<MusclePath> paper_paths() { return model::muscle_paths_of(model::paper_model().muscles); }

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
        model::WrapCircle w{s + 1, b0, Vec2(L, 0), 0.005 + 0.015 * unit(rng), std::nullopt};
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
// MuJoCo's qpos = theta - offsets (MjcfArm::joint_offsets; empty: none).
Differences compare(const std::string& xml, const Chain& chain, const std::vector<MusclePath>& muscles,
                    const std::string& name, int configurations = 20, const Vec2& origin = Vec2::Zero(),
                    std::vector<std::string> names = {}, const std::vector<double>& offsets = {}) {
  const MujocoModel mj = load(xml, name);
  const int n = chain.joints(), m = static_cast<int>(muscles.size());
  EXPECT_EQ(mj.m->nq, n);
  EXPECT_EQ(mj.m->nv, n);
  EXPECT_EQ(mj.m->nu, m);
  if (names.empty())  // to_mjcf's
    for (int i = 0; i < m; ++i) names.push_back(fmt::format("muscle{}", i + 1));
  std::vector<int> tendon(m);  // MuJoCo's index of muscle i's tendon
  for (int i = 0; i < m; ++i) {
    tendon[i] = mj_name2id(mj.m.get(), mjOBJ_TENDON, names[i].c_str());
    EXPECT_GE(tendon[i], 0) << names[i];
  }
  std::mt19937 rng(17);
  std::uniform_real_distribution<double> angle(-1.5, 1.5);
  Differences d;
  std::vector<mjtNum> full(static_cast<std::size_t>(n) * n);
  const int tip = mj_name2id(mj.m.get(), mjOBJ_SITE, "end_point");
  EXPECT_GE(tip, 0);
  for (int c = 0; c < configurations; ++c) {
    VecX<double> th(n);
    for (int i = 0; i < n; ++i) {
      th[i] = mj.d->qpos[i] = angle(rng);
      if (!offsets.empty()) th[i] += offsets[std::size_t(i)];
    }
    mj_forward(mj.m.get(), mj.d.get());
    mj_fullM(mj.m.get(), full.data(), mj.d->qM);
    const model::Frames<double> f = model::frames(chain, th);
    const model::MusclePathsKinematics<double> k = model::muscle_paths_kinematics(muscles, f);
    const model::MatX<double> M = model::mass_matrix(chain, f);
    for (int i = 0; i < m; ++i) {
      const int wraps = model::path_kinematics(muscles[i], f).wrapped;
      d.wrapped += wraps;
      d.unwrapped += static_cast<int>(muscles[i].wraps.size()) - wraps;
      d.q = test::worst(d.q, std::abs(mj.d->ten_length[tendon[i]] - k.q[i]));
      for (int l = 0; l < n; ++l) d.W = test::worst(d.W, std::abs(mj.d->ten_J[tendon[i] * n + l] + k.W(l, i)));
    }
    for (int r = 0; r < n; ++r)
      for (int s = 0; s < n; ++s) d.M = test::worst(d.M, std::abs(full[r * n + s] - M(r, s)));
    const Vec2 x = model::end_point(chain, f) + origin;  // mskstab's base frame sits at joint 1
    d.x = test::worst(d.x, std::hypot(mj.d->site_xpos[3 * tip] - x[0], mj.d->site_xpos[3 * tip + 1] - x[1]));
  }
  return d;
}

// The paper's arm in MuJoCo: the same muscle lengths, moments, mass matrix and end point.
TEST(Mjcf, ThePapersArmIsMujocosArm) {
  const Differences d = compare(to_mjcf(paper_chain(), paper_paths()), paper_chain(), paper_paths(), "paper");
  EXPECT_LT(d.q, 1e-12);
  EXPECT_LT(d.W, 1e-12);
  EXPECT_LT(d.M, 1e-12);
  EXPECT_LT(d.x, 1e-12);
  std::printf("paper arm vs MuJoCo %s: |dq| %.2g m, |dW| %.2g m, |dM| %.2g kg m^2, |dx| %.2g m\n", mj_versionString(),
              d.q, d.W, d.M, d.x);
}

// Every preset of model/planar_arm.hpp in MuJoCo, 20 configurations each: to 1e-12.
TEST(Mjcf, EveryPresetIsMujocosArm) {
  for (model::ArmPreset p : {model::ArmPreset::Paper, model::ArmPreset::TwoLinkFour, model::ArmPreset::TwoLinkEight,
                             model::ArmPreset::ThreeLinkTen}) {
    const model::PlanarArm a = model::preset_arm(p);
    const std::string name = mskstab::to_string(p);
    const Differences d = compare(to_mjcf(a.chain, a.muscles), a.chain, a.muscles, name);
    EXPECT_LT(d.q, 1e-12) << name;
    EXPECT_LT(d.W, 1e-12) << name;
    EXPECT_LT(d.M, 1e-12) << name;
    EXPECT_LT(d.x, 1e-12) << name;
    std::printf("preset %s (%d links, %d muscles) vs MuJoCo: |dq| %.2g m, |dW| %.2g m, |dM| %.2g kg m^2, |dx| %.2g m\n",
                name.c_str(), a.joints(), a.muscle_count(), d.q, d.W, d.M, d.x);
  }
}

// The arm of configs/own_arm.toml ([[arm.links]], [[arm.muscles]]: a via point and a circle wrapped
// on the side of its side site) in MuJoCo, 20 configurations: to 1e-10.
TEST(Mjcf, TheOwnArmExampleIsMujocosArm) {
  const Config c = load_config(std::filesystem::path(MSKSTAB_SOURCE_DIR) / "configs" / "own_arm.toml");
  const model::PlanarArm a = scenario::build_planar_arm(c.setup);
  ASSERT_EQ(a.muscles.size(), 6u);
  ASSERT_EQ(a.muscles[5].wraps.size(), 1u);
  // Written with its muscles' names (MuJoCo compiles it, below), which read back.
  const std::string xml = to_mjcf(a.chain, a.muscles, "own_arm", a.muscle_names);
  EXPECT_EQ(from_mjcf(xml).muscle_names, a.muscle_names);
  const Differences d = compare(xml, a.chain, a.muscles, "own_arm", 20, Vec2::Zero(), a.muscle_names);
  EXPECT_LT(d.q, 1e-10);
  EXPECT_LT(d.W, 1e-10);
  EXPECT_LT(d.M, 1e-10);
  EXPECT_LT(d.x, 1e-10);
  EXPECT_GT(d.wrapped, 0);
  EXPECT_GT(d.unwrapped, 0);
  std::printf(
      "configs/own_arm.toml vs MuJoCo: |dq| %.2g m, |dW| %.2g m, |dM| %.2g kg m^2, |dx| %.2g m (wrapped in %d "
      "of 20)\n",
      d.q, d.W, d.M, d.x, d.wrapped);
}

// Random chains of 2 to 5 links with via points, 20 configurations each: to 1e-10.
TEST(Mjcf, RandomArmsWithViaPointsAreMujocos) {
  Differences worst;
  for (int n = 2; n <= 5; ++n)
    for (int m : {n + 1, 2 * n + 2}) {
      const auto [chain, muscles] = random_arm(n, m, 31 * n + m);
      const Differences d = compare(to_mjcf(chain, muscles), chain, muscles, fmt::format("random{}x{}", n, m));
      worst.q = test::worst(worst.q, d.q), worst.W = test::worst(worst.W, d.W);
      worst.M = test::worst(worst.M, d.M), worst.x = test::worst(worst.x, d.x);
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
      const Differences d = compare(to_mjcf(chain, muscles), chain, muscles, fmt::format("wrap{}x{}", n, m), 50);
      worst.q = test::worst(worst.q, d.q), worst.W = test::worst(worst.W, d.W);
      worst.M = test::worst(worst.M, d.M), worst.x = test::worst(worst.x, d.x);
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

// Reading what was written gives the same arm (the numbers are written in their shortest exact form).
TEST(Mjcf, MuscleNamesAreWrittenAndChecked) {
  const std::vector<std::string> names{"delt_ant", "delt_post", "biceps", "triceps_lat", "bi_flex", "bi_ext"};
  const MjcfArm back = from_mjcf(to_mjcf(paper_chain(), paper_paths(), "paper", names));
  EXPECT_EQ(back.muscle_names, names);
  std::vector<std::string> twice = names;
  twice[3] = "biceps";
  test::ExpectInputError([&] { to_mjcf(paper_chain(), paper_paths(), "paper", twice); }, {"muscle_names[3]"});
}

TEST(Mjcf, ReadingWhatWasWrittenGivesTheSameArm) {
  std::vector<std::pair<Chain, std::vector<MusclePath>>> arms{{paper_chain(), paper_paths()}};
  for (int n = 2; n <= 4; ++n) arms.push_back(random_arm(n, 2 * n + 4, 97 * n + 2 * n + 4, true));
  int compared = 0;
  for (const auto& [chain, muscles] : arms) {
    try {
      model::validate(chain, muscles);
    } catch (const InputError&) { continue; }
    const MjcfArm back = from_mjcf(to_mjcf(chain, muscles));
    ASSERT_EQ(back.chain.joints(), chain.joints());
    for (int i = 0; i < chain.joints(); ++i) {
      const model::Link &a = chain.links[i], &b = back.chain.links[i];
      if (i + 1 < chain.joints()) { EXPECT_EQ(a.length, b.length); }
      EXPECT_EQ(a.mass, b.mass);
      EXPECT_EQ(a.com, b.com);
      EXPECT_EQ(a.inertia, b.inertia);
      EXPECT_EQ(a.viscosity, b.viscosity);
    }
    EXPECT_EQ(back.chain.effector().body, chain.effector().body);
    EXPECT_EQ(back.chain.effector().point, chain.effector().point);
    ASSERT_EQ(back.muscles.size(), muscles.size());
    for (std::size_t k = 0; k < muscles.size(); ++k) {
      ASSERT_EQ(back.muscles[k].points.size(), muscles[k].points.size());
      for (std::size_t j = 0; j < muscles[k].points.size(); ++j) {
        EXPECT_EQ(back.muscles[k].points[j].body, muscles[k].points[j].body);
        EXPECT_EQ(back.muscles[k].points[j].point, muscles[k].points[j].point);
      }
      ASSERT_EQ(back.muscles[k].wraps.size(), muscles[k].wraps.size());
      for (std::size_t j = 0; j < muscles[k].wraps.size(); ++j) {
        const model::WrapCircle &a = muscles[k].wraps[j], &b = back.muscles[k].wraps[j];
        EXPECT_EQ(a.segment, b.segment);
        EXPECT_EQ(a.body, b.body);
        EXPECT_EQ(a.centre, b.centre);
        EXPECT_EQ(a.radius, b.radius);
        EXPECT_EQ(a.side, b.side);
      }
      EXPECT_EQ(back.muscle_names[k], fmt::format("muscle{}", k + 1));
    }
    ASSERT_EQ(back.notes.size(), 1u);  // only the <option> that sets gravity off
    EXPECT_TRUE(back.notes[0].starts_with("<option>")) << back.notes[0];
    ++compared;
  }
  EXPECT_GE(compared, 3);
}

// A model as people write it: default classes (childclass, class), degrees, the first body away
// from the origin, a muscle actuator, an unactuated tendon, a tendon from distal to proximal, and
// what does not change the arm (lights, options, contact, materials, visual geoms, limits). Read by
// mskstab and compiled by MuJoCo, the two arms agree.
constexpr const char* kHandWritten = R"(<mujoco model="two-link arm">
  <compiler angle="degree"/>
  <option timestep="0.002" gravity="0 0 0"/>
  <visual><global offwidth="800"/></visual>
  <asset><material name="bone" rgba="0.9 0.9 0.8 1"/></asset>
  <default>
    <joint damping="0.5" range="-90 150" limited="true"/>
    <site size="0.005"/>
    <default class="muscle"><site rgba="1 0 0 1"/></default>
    <default class="arm"><joint damping="1.0"/><geom type="capsule" size="0.02" material="bone"/></default>
  </default>
  <worldbody>
    <light pos="0 0 2"/>
    <geom name="floor" type="plane" size="1 1 0.1"/>
    <site name="chest" class="muscle" pos="0.05 0.3 0"/>
    <site name="back" pos="-0.1 0.24 0"/>
    <body name="upper" pos="0.1 0.25 0" childclass="arm">
      <joint name="shoulder"/>
      <inertial pos="0.15 0 0" mass="1.7" diaginertia="0.01 0.01 0.011"/>
      <geom fromto="0 0 0 0.3 0 0"/>
      <site name="biceps_origin" pos="0.05 0.03 0"/>
      <site name="triceps_origin" pos="0.06 -0.03 0"/>
      <geom name="elbow_wrap" type="cylinder" pos="0.3 0 0" size="0.02 0.02" contype="0" conaffinity="0"/>
      <site name="elbow_back" pos="0.3 -0.06 0"/>
      <body name="fore" pos="0.3 0 0">
        <joint name="elbow" damping="0.7"/>
        <inertial pos="0.12 0.01 0" mass="0.9" fullinertia="0.002 0.004 0.005 0 0 0"/>
        <site name="biceps_insertion" pos="0.05 0.015 0"/>
        <site name="triceps_insertion" pos="-0.02 -0.015 0"/>
        <site name="end_point" pos="0.25 0 0"/>
      </body>
    </body>
  </worldbody>
  <contact><exclude body1="upper" body2="fore"/></contact>
  <tendon>
    <spatial name="pectoralis"><site site="chest"/><site site="biceps_origin"/></spatial>
    <spatial name="biceps"><site site="chest"/><site site="biceps_origin"/><site site="biceps_insertion"/></spatial>
    <spatial name="triceps"><site site="triceps_insertion"/><geom geom="elbow_wrap" sidesite="elbow_back"/><site site="triceps_origin"/></spatial>
    <spatial name="unused"><site site="back"/><site site="triceps_origin"/></spatial>
  </tendon>
  <actuator>
    <general name="biceps" tendon="biceps" gear="-1"/>
    <motor name="triceps" tendon="triceps" gear="-1"/>
    <muscle name="pectoralis" tendon="pectoralis"/>
  </actuator>
</mujoco>
)";

TEST(Mjcf, AHandWrittenModelReadsAsMujocoCompilesIt) {
  const MjcfArm a = from_mjcf(kHandWritten, "arm.xml");
  ASSERT_EQ(a.chain.joints(), 2);
  EXPECT_EQ(a.chain.links[0].viscosity, 1.0);  // the childclass's, over the top default's 0.5
  EXPECT_EQ(a.chain.links[1].viscosity, 0.7);
  EXPECT_EQ(a.chain.links[0].inertia, 0.011);
  EXPECT_EQ(a.chain.links[1].inertia, 0.005);
  EXPECT_EQ(a.muscle_names, (std::vector<std::string>{"biceps", "triceps", "pectoralis"}));
  EXPECT_EQ(a.muscles[1].points.front().body, 1);  // read from distal to proximal, turned round
  ASSERT_EQ(a.muscles[1].wraps.size(), 1u);
  EXPECT_TRUE(a.muscles[1].wraps[0].side.has_value());
  const std::string notes = fmt::format("{}", fmt::join(a.notes, "\n"));
  for (const char* n : {"<light>", "<option>", "<contact>", "<visual>", "<asset>", "joint limits", "geoms",
                        "force-length-velocity", "\"unused\""})
    EXPECT_NE(notes.find(n), std::string::npos) << n << " not in the notes:\n" << notes;
  const Differences d = compare(kHandWritten, a.chain, a.muscles, "handwritten", 50, Vec2(0.1, 0.25), a.muscle_names);
  EXPECT_LT(d.q, 1e-12);
  EXPECT_LT(d.W, 1e-12);
  EXPECT_LT(d.M, 1e-12);
  EXPECT_LT(d.x, 1e-12);
  EXPECT_GT(d.wrapped, 5);
  std::printf("hand-written model: %d wrapped states; |dq| %.2g, |dW| %.2g, |dM| %.2g, |dx| %.2g\n", d.wrapped, d.q,
              d.W, d.M, d.x);
}

// Inertia from geoms, as MuJoCo's compiler takes it (inertiafromgeom "auto", the default, for a body
// without <inertial>; "true" for every body): capsules and cylinders along fromto and along z,
// spheres with a mass, boxes, ellipsoids, the wrapping cylinder itself, a default class's density, a
// group outside inertiagrouprange and a massless visual geom left out.
constexpr const char* kFromGeoms = R"(<mujoco model="from geoms">
  <compiler inertiagrouprange="0 2"/>
  <default>
    <geom density="1100"/>
    <default class="bone"><geom type="capsule" size="0.025"/></default>
  </default>
  <worldbody>
    <site name="chest" pos="-0.03 0.02 0"/>
    <site name="back" pos="0.03 -0.02 0"/>
    <body name="upper">
      <joint name="shoulder" type="hinge" axis="0 0 1" damping="1"/>
      <geom class="bone" fromto="0 0 0 0.3 0 0"/>
      <geom type="sphere" pos="0.3 0 0" size="0.03" mass="0.2"/>
      <geom type="box" pos="0.1 0.01 0" size="0.05 0.02 0.02" group="3"/>
      <geom type="capsule" pos="0.15 0.01 0" size="0.01 0.05"/>
      <geom name="elbow_wrap" type="cylinder" pos="0.3 0 0" size="0.04 0.02"/>
      <site name="upper_front" pos="0.12 0.03 0"/>
      <site name="upper_back" pos="0.12 -0.03 0"/>
      <site name="elbow_side" pos="0.3 -0.08 0"/>
      <body name="fore" pos="0.3 0 0">
        <joint name="elbow" type="hinge" axis="0 0 1" damping="0.5"/>
        <geom type="cylinder" fromto="0 0 0 0.25 0.01 0" size="0.02"/>
        <geom type="box" pos="0.2 0.01 0" size="0.04 0.03 0.02"/>
        <geom type="ellipsoid" pos="0.1 -0.01 0" size="0.03 0.02 0.01"/>
        <geom type="sphere" pos="0.05 0 0" size="0.01" density="0"/>
        <site name="fore_front" pos="0.06 0.02 0"/>
        <site name="fore_back" pos="-0.05 -0.01 0"/>
        <site name="end_point" pos="0.25 0 0"/>
      </body>
    </body>
  </worldbody>
  <tendon>
    <spatial name="flexor"><site site="chest"/><site site="upper_front"/></spatial>
    <spatial name="extensor"><site site="back"/><site site="upper_back"/></spatial>
    <spatial name="biceps"><site site="chest"/><site site="fore_front"/></spatial>
    <spatial name="triceps"><site site="upper_back"/><geom geom="elbow_wrap" sidesite="elbow_side"/><site site="fore_back"/></spatial>
  </tendon>
  <actuator>
    <general tendon="flexor" name="flexor" gear="-1"/>
    <general tendon="extensor" name="extensor" gear="-1"/>
    <general tendon="biceps" name="biceps" gear="-1"/>
    <general tendon="triceps" name="triceps" gear="-1"/>
  </actuator>
</mujoco>
)";

TEST(Mjcf, InertiaFromGeomsIsMujocos) {
  const auto check = [](const std::string& xml, const std::string& name) -> MjcfArm {
    const MjcfArm a = from_mjcf(xml, name);
    EXPECT_EQ(a.chain.joints(), 2);
    const Differences d = compare(xml, a.chain, a.muscles, name, 20, Vec2::Zero(), a.muscle_names);
    EXPECT_LT(d.q, 1e-12) << name;
    EXPECT_LT(d.W, 1e-12) << name;
    EXPECT_LT(d.M, 1e-12) << name;
    EXPECT_LT(d.x, 1e-12) << name;
    std::printf(
        "%s: link masses %.6g, %.6g kg, inertias %.6g, %.6g kg m^2; vs MuJoCo |dM| %.2g, |dq| %.2g, |dW| %.2g\n",
        name.c_str(), a.chain.links[0].mass, a.chain.links[1].mass, a.chain.links[0].inertia, a.chain.links[1].inertia,
        d.M, d.q, d.W);
    return a;
  };
  const MjcfArm geoms = check(kFromGeoms, "from geoms");
  // By hand: link 1's capsule of 1100 kg/m^3 (r 25 mm, 0.3 m), the sphere of 0.2 kg, the capsule along
  // z and the wrapping cylinder; the box in group 3 is left out.
  const double pi = std::numbers::pi, r = 0.025;
  const double capsule = 1100 * (pi * r * r * 0.3 + 4.0 / 3 * pi * r * r * r);
  const double along_z = 1100 * (pi * 0.01 * 0.01 * 0.1 + 4.0 / 3 * pi * 1e-6), wrap = 1100 * pi * 0.04 * 0.04 * 0.04;
  EXPECT_NEAR(geoms.chain.links[0].mass, capsule + 0.2 + along_z + wrap, 1e-14);
  // "auto" with an <inertial> on link 1: link 1 from it, link 2 from its geoms; "true": both from geoms.
  std::string mixed = kFromGeoms;
  mixed.replace(mixed.find(R"(<geom class="bone")"), 0,
                R"(<inertial pos="0.15 0 0" mass="1.7" diaginertia="0.01 0.01 0.011"/>)");
  const MjcfArm m = check(mixed, "inertial and geoms");
  EXPECT_EQ(m.chain.links[0].mass, 1.7);
  EXPECT_EQ(m.chain.links[1].mass, geoms.chain.links[1].mass);
  std::string forced = mixed;
  forced.replace(forced.find(R"(<compiler )"), 10, R"(<compiler inertiafromgeom="true" )");
  const MjcfArm f = check(forced, "inertiafromgeom true");
  EXPECT_EQ(f.chain.links[0].mass, geoms.chain.links[0].mass);
  // A mesh geom's inertia is refused with its element and line.
  std::string mesh = kFromGeoms;
  mesh.replace(mesh.find(R"(<geom type="box" pos="0.2 0.01 0")"), 0, R"(<geom type="mesh" mesh="hand"/>)");
  try {
    from_mjcf(mesh, "mesh.xml");
    ADD_FAILURE() << "a mesh geom's inertia was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("mesh.xml:23: <geom> is a mesh geom"), std::string::npos) << e.what();
  }
}

// The arm of `xml` (to_mjcf's) with each body's frame turned about z by `turn` in its parent and
// its contents (points, geoms, inertial, the next body) given in a frame turned by `along` from
// the link's, each rotation written another way (quat, euler in degrees, axisangle, xyaxes): the
// same arm, whose joint angles are mskstab's less turn_i + along_i - along_{i-1}.
// With `radians`, angles in radians and eulerseq "ZYX" (the z angle first), and each inertial turned too.
std::string turned(const std::string& xml, const std::vector<double>& turn, const std::vector<double>& along,
                   bool radians = false) {
  pugi::xml_document doc;
  EXPECT_TRUE(doc.load_string(xml.c_str()));
  pugi::xml_node mujoco = doc.child("mujoco");
  mujoco.child("compiler").attribute("angle") = radians ? "radian" : "degree";
  if (radians) mujoco.child("compiler").append_attribute("eulerseq") = "ZYX";
  const auto rotate = [](pugi::xml_node e, double a) {
    if (!e.attribute("pos")) return;
    std::istringstream in(e.attribute("pos").value());
    double x = 0, y = 0, z = 0;
    in >> x >> y >> z;
    e.attribute("pos") =
        fmt::format("{} {} {}", std::cos(a) * x - std::sin(a) * y, std::sin(a) * x + std::cos(a) * y, z).c_str();
  };
  pugi::xml_node body = mujoco.child("worldbody").child("body");
  for (std::size_t i = 0; body; ++i, body = body.child("body")) {
    const double t = turn[i], deg = radians ? t : t * 180 / std::numbers::pi;
    switch (i % 4) {
      case 0:
        body.append_attribute("quat") = fmt::format("{} 0 0 {}", std::cos(t / 2), std::sin(t / 2)).c_str();
        break;
      case 1:
        body.append_attribute("euler") = (radians ? fmt::format("{} 0 0", deg) : fmt::format("0 0 {}", deg)).c_str();
        break;
      case 2:
        body.append_attribute("axisangle") = fmt::format("0 0 -2 {}", -deg).c_str();
        break;
      default:
        body.append_attribute("xyaxes") =
            fmt::format("{} {} 0 {} {} 0", std::cos(t), std::sin(t), -std::sin(t), std::cos(t)).c_str();
    }
    for (pugi::xml_node e : body.children())
      if (std::string(e.name()) != "joint") rotate(e, along[i]);
    if (radians) body.child("inertial").append_attribute("quat") = "0.8 0 0 0.6";  // Izz stays
  }
  std::ostringstream out;
  doc.save(out);
  return out.str();
}

// Frames turned about z, and next joints off the bodies' x axes, as MuJoCo models are often written:
// mskstab reads the same arm (its link frames along the links) and says how the joint angles map;
// MuJoCo compiles the turned model and agrees at qpos = theta - offsets, to 1e-10.
TEST(Mjcf, TurnedFramesAreMujocos) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> angle(-2.5, 2.5);
  int compared = 0;
  for (const auto& [chain, muscles] :
       {random_arm(3, 8, 301, true), random_arm(4, 9, 402), random_arm(2, 5, 11, true), random_arm(4, 10, 403, true)}) {
    model::validate(chain, muscles);
    const int n = chain.joints();
    const bool radians = compared % 2 == 1;
    ++compared;
    std::vector<double> turn(n), along(n, 0.0), offsets(n);
    for (int i = 0; i < n; ++i) turn[i] = angle(rng);
    for (int i = 0; i + 1 < n; ++i) along[i] = angle(rng);  // the last link's x axis is its end point's
    for (int i = 0; i < n; ++i) offsets[i] = turn[i] + along[i] - (i > 0 ? along[i - 1] : 0.0);
    const std::string xml = turned(to_mjcf(chain, muscles), turn, along, radians);
    const MjcfArm back = from_mjcf(xml);
    ASSERT_EQ(back.joint_offsets.size(), std::size_t(n));
    for (int i = 0; i < n; ++i) {
      EXPECT_NEAR(std::remainder(back.joint_offsets[i] - offsets[i], 2 * std::numbers::pi), 0, 1e-12) << i;
      EXPECT_NEAR(back.chain.links[i].length, chain.links[i].length, 1e-12);
      EXPECT_NEAR((back.chain.links[i].com - chain.links[i].com).norm(), 0, 1e-12);
    }
    for (std::size_t k = 0; k < muscles.size(); ++k)
      for (std::size_t j = 0; j < muscles[k].points.size(); ++j)
        EXPECT_NEAR((back.muscles[k].points[j].point - muscles[k].points[j].point).norm(), 0, 1e-12);
    EXPECT_TRUE(std::any_of(back.notes.begin(), back.notes.end(),
                            [](const std::string& s) { return s.starts_with("joint angles: mskstab's theta_i"); }));
    const Differences d =
        compare(xml, back.chain, back.muscles, fmt::format("turned{}", n), 20, Vec2::Zero(), {}, back.joint_offsets);
    EXPECT_LT(d.q, 1e-10);
    EXPECT_LT(d.W, 1e-10);
    EXPECT_LT(d.M, 1e-10);
    EXPECT_LT(d.x, 1e-10);
    std::printf("turned frames, %d links (%s) vs MuJoCo: |dq| %.2g m, |dW| %.2g m, |dM| %.2g kg m^2, |dx| %.2g m\n", n,
                radians ? "radians, eulerseq ZYX, inertials turned" : "degrees", d.q, d.W, d.M, d.x);
  }
  EXPECT_EQ(compared, 4);
  // One orientation per element, as MuJoCo requires; a zero turn about any axis is no turn.
  const std::string base = to_mjcf(paper_chain(), paper_paths());
  const std::string link2 = R"(<body name="link2")";
  std::string two = base, none = base, z = base;
  two.replace(two.find(link2), link2.size(), R"(<body name="link2" quat="1 0 0 0" euler="0 0 1")");
  test::ExpectInputError([&] { from_mjcf(two, "two.xml"); }, {"<body name=\"link2\">", "2 orientations"});
  none.replace(none.find(link2), link2.size(), R"(<body name="link2" axisangle="1 0 0 0")");
  EXPECT_EQ(from_mjcf(none).joint_offsets, std::vector<double>(2, 0.0));
  z.replace(z.find(link2), link2.size(), R"(<body name="link2" zaxis="0 0 2")");
  EXPECT_EQ(from_mjcf(z).joint_offsets, std::vector<double>(2, 0.0));
}

// What is not supported is refused with the element and its line.
TEST(Mjcf, TheUnsupportedIsRefusedWithItsElementAndLine) {
  const std::string base = kHandWritten;
  const auto refuse = [&](const std::string& from, const std::string& to, std::vector<std::string> parts) {
    std::string text = base;
    const auto at = text.find(from);
    ASSERT_NE(at, std::string::npos) << from;
    text.replace(at, from.size(), to);
    try {
      from_mjcf(text, "arm.xml");
      ADD_FAILURE() << "accepted: " << to;
    } catch (const InputError& e) {
      for (const std::string& part : parts)
        EXPECT_NE(std::string(e.what()).find(part), std::string::npos) << e.what() << "\nmissing: " << part;
    }
  };
  refuse(R"(<joint name="elbow" damping="0.7"/>)", R"(<joint name="elbow" type="slide"/>)",
         {"arm.xml:26: <joint name=\"elbow\">", "slide joint"});
  refuse(R"(<joint name="shoulder"/>)", R"(<joint name="shoulder" axis="0 1 0"/>)",
         {"arm.xml:18: <joint name=\"shoulder\">", "about +z"});
  refuse(R"(<joint name="shoulder"/>)", R"(<freejoint/>)", {"arm.xml:18: <freejoint>", "frees the body"});
  refuse(R"(<body name="fore" pos="0.3 0 0">)", R"(<body name="fore" pos="0.3 0 0" euler="10 0 30">)",
         {"arm.xml:25: <body name=\"fore\">", "rotated (euler) out of the plane"});
  refuse(R"(<body name="fore" pos="0.3 0 0">)", R"(<body name="fore" pos="0.3 0 0" quat="1 0.1 0 0">)",
         {"arm.xml:25: <body name=\"fore\">", "rotated (quat) out of the plane"});
  refuse(R"(<body name="fore" pos="0.3 0 0">)", R"(<body name="fore" pos="0 0 0">)",
         {"arm.xml:25", "lies at its parent's joint"});
  refuse(R"(<compiler angle="degree"/>)", R"(<compiler angle="degree" eulerseq="xyw"/>)", {"arm.xml:2", "eulerseq"});
  refuse(R"(<spatial name="unused"><site site="back"/><site site="triceps_origin"/></spatial>)",
         R"(<fixed name="unused"><joint joint="elbow" coef="1"/></fixed>)",
         {"arm.xml:39: <fixed name=\"unused\">", "fixed tendon"});
  refuse(R"(type="cylinder" pos="0.3 0 0")", R"(type="sphere" pos="0.3 0 0")",
         {"arm.xml:38: <geom>", "not a named cylinder"});
  refuse(R"(<compiler angle="degree"/>)", R"(<compiler angle="degree" inertiafromgeom="true"/>)",
         {"<body name=\"fore\">", "no geom with mass"});
  refuse(R"(<compiler angle="degree"/>)", R"(<compiler angle="degree" inertiafromgeom="yes"/>)",
         {"arm.xml:2: <compiler>", "auto, true or false"});
  refuse(R"(<contact>)", R"(<equality><weld body1="fore"/></equality><contact>)", {"<equality>", "not supported"});
  refuse(R"(<joint name="elbow" damping="0.7"/>)", R"(<joint name="elbow" stiffness="3"/>)", {"stiffness"});
  refuse(R"(<motor name="triceps" tendon="triceps" gear="-1"/>)", R"(<motor name="triceps" joint="elbow"/>)",
         {"arm.xml:43: <motor name=\"triceps\">", "drives no tendon"});
  refuse(R"(<site name="back" pos="-0.1 0.24 0"/>)", R"(<site name="back" pos="-0.1 0.24 0.1"/>)",
         {"arm.xml:16: <site name=\"back\">", "plane z = 0"});
  refuse(R"(</worldbody>)", R"(</worldbody)", {"arm.xml:3", "not well-formed"});
  refuse(R"(<option timestep="0.002" gravity="0 0 0"/>)", R"(<option gravity="0 -9.81 0"/>)",
         {"arm.xml:3: <option>", "gravity (0, -9.81, 0) in the arm's plane"});
}

// What the writer writes is validated first: an invalid chain is refused with the field.
TEST(Mjcf, AnInvalidChainIsRefused) {
  Chain c = paper_chain();
  c.links[0].length = -1;
  test::ExpectInputError([&] { to_mjcf(c, paper_paths()); }, {"links[1].length = -1 m"});
}

}  // namespace
}  // namespace mskstab::io
