// The repeat and control sections: Table III defaults, nested sections, enums, range errors that
// name the key, and the conversion to the core parameter structs.
#include <gtest/gtest.h>

#include <numbers>

#include "evtr/app/config.hpp"

namespace evtr::app {
namespace {

TEST(RepeatConfig, DefaultsAreThePapersTableIII) {
  const Config c;
  EXPECT_EQ(c.repeat.search_half_width, 4);
  EXPECT_EQ(c.repeat.g_theta, 6e-3);  // tuned in the simulator (docs/results.md); the paper: 1.5e-3
  EXPECT_EQ(c.repeat.g_rho, 1e-2);  // tuned with the peak along-path estimate; the paper: 1.5e-5
  EXPECT_EQ(c.control.controller, ControllerKind::smc);
  const LocaliserConfig l = c.localiser_config(0.2, false);
  EXPECT_EQ(l.goal_spacing_m, 0.2);
  EXPECT_NEAR(l.goal_heading_tolerance_rad, 5.0 * std::numbers::pi / 180.0, 1e-15);
  EXPECT_EQ(l.T_base_camera.x_m, 0.2);
  EXPECT_TRUE(evtr::validate(l).has_value());
}

TEST(RepeatConfig, ReadsNestedSectionsAndEnums) {
  auto c = parse_config(
      "repeat:\n  threshold_on: raw\n  rho_bar: 500\n  lost_distance_m: 2\n"
      "control:\n  controller: polar\n  speed_mps: 1.2\n  limits:\n    a_max_mps2: 0.5\n  polar:\n    k_alpha: 4\n"
      "  smc:\n    phi2: 2\n",
      "r.yaml");
  ASSERT_TRUE(c) << c.error().message;
  EXPECT_EQ(c->repeat.threshold_on, AlongPathThreshold::raw);
  EXPECT_EQ(c->repeat.rho_bar, 500.0);
  EXPECT_EQ(c->control.controller, ControllerKind::polar);
  EXPECT_EQ(c->control.limits.a_max_mps2, 0.5);
  EXPECT_EQ(c->polar_config().k_alpha, 4.0);
  EXPECT_EQ(c->polar_config().speed_mps, 1.2);
  EXPECT_EQ(c->smc_config().phi2, 2.0);
  EXPECT_EQ(c->smc_config().speed_mps, 1.2);
  EXPECT_TRUE(c->localiser_config(0.3, true).circular);
}

TEST(RepeatConfig, ErrorsNameTheKey) {
  auto expect_error = [](const char* text, const char* key) {
    auto c = parse_config(text, "bad.yaml");
    ASSERT_FALSE(c) << text;
    EXPECT_NE(c.error().message.find(key), std::string::npos) << c.error().message;
  };
  expect_error("control:\n  smc:\n    lambda3: 1\n", "control.smc.lambda3");
  expect_error("control:\n  controller: pid\n", "control.controller");
  expect_error("control:\n  speed_mps: 3.0\n", "control.speed_mps");
  expect_error("control:\n  polar:\n    k_beta: 1\n", "control.polar.k_beta");
  expect_error("repeat:\n  search_half_width: 0\n", "repeat.search_half_width");
  expect_error("repeat:\n  rho_bar: 5\n", "repeat.rho_bar");
  expect_error("repeat:\n  goal_heading_tolerance_deg: 0\n", "repeat.goal_heading_tolerance_deg");
}

TEST(RepeatConfig, DumpParsesBack) {
  Config c;
  c.repeat.g_rho = 3e-5;
  c.control.smc.c3 = -0.0007;
  auto back = parse_config(dump_config(c), "dump.yaml");
  ASSERT_TRUE(back) << back.error().message;
  EXPECT_EQ(back->repeat.g_rho, 3e-5);
  EXPECT_EQ(back->control.smc.c3, -0.0007);
  EXPECT_EQ(dump_config(*back), dump_config(c));
}

}  // namespace
}  // namespace evtr::app
