#include "mskstab/io/inspect.hpp"

#include "helpers.hpp"

namespace mskstab::io {
namespace {

TEST(Inspect, ModelAtTheTargetWithItsUnits) {
  const model::ArmModel m = model::paper_model();
  const Vec2 th = model::inverse_kinematics(m.arm, Vec2(-0.2, 0.2), model::Branch::Up);
  const nlohmann::json j = inspect_json(m, th, model::uniform_k_e(200));
  for (const char* key : {"theta_d", "x_d", "J", "W", "Jhat", "q_d", "v_d", "M", "K_ff", "K_ff_eigenvalues", "units"})
    EXPECT_TRUE(j.contains(key)) << key;
  EXPECT_TRUE(j["v_d_positive"].get<bool>());
  EXPECT_NEAR(j["x_d"][0].get<double>(), -0.2, 1e-12);
  EXPECT_NEAR(j["K_ff_eigenvalues"][0].get<double>(), 1.0355, 1e-4);
  const nlohmann::json none = inspect_json(m, th, Vec6::Zero());  // FB: no feedforward
  EXPECT_EQ(none["K_ff"], nlohmann::json::parse("[[0.0, 0.0], [0.0, 0.0]]"));
}

}  // namespace
}  // namespace mskstab::io
