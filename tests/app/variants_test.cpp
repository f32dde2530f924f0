// Named variants of the repeat methods (evtr/app/variants.hpp): what each sets, that the rest of
// the config is kept, the labels of suite columns, and errors that name the known variants.
#include <gtest/gtest.h>

#include "evtr/app/variants.hpp"

namespace evtr::app {
namespace {

TEST(Variants, EventAsInThePaperTurnsOffEveryAdditionOfOurs) {
  Config base;
  base.control.speed_mps = 0.9;  // not the variant's: kept
  auto c = variant_config(base, RepeatMethod::event, "paper");
  ASSERT_TRUE(c) << c.error().message;
  EXPECT_EQ(c->repeat.g_theta, 1.5e-3);
  EXPECT_EQ(c->repeat.g_rho, 1.5e-5);
  EXPECT_EQ(c->repeat.threshold_on, AlongPathThreshold::score);
  EXPECT_EQ(c->repeat.rho_bar, 0.1);
  EXPECT_FALSE(c->match.subpixel);
  EXPECT_FALSE(c->repeat.turn_correction);
  EXPECT_EQ(c->repeat.min_correction_speed_mps, 0.0);
  EXPECT_FALSE(c->repeat.driven_past);
  EXPECT_FALSE(c->control.brake_for_stops);
  EXPECT_EQ(c->control.speed_mps, 0.9);
  EXPECT_EQ(c->frames.n_events, base.frames.n_events);
  // The shipped defaults have them on: the variant is a change.
  EXPECT_TRUE(base.match.subpixel);
  EXPECT_TRUE(base.repeat.driven_past);
  EXPECT_TRUE(base.control.brake_for_stops);
  EXPECT_GT(base.repeat.min_correction_speed_mps, 0.0);
}

TEST(Variants, BaselinesAsPublishedPinTheirLaunchFiles) {
  Config base;
  base.baseline.k_theta_per_image = 0.2;  // a tuned value: the variant puts theirs back
  base.baseline.search_half_width = 6;
  for (RepeatMethod m : {RepeatMethod::dallosto, RepeatMethod::nourizadeh}) {
    auto c = variant_config(base, m, "published");
    ASSERT_TRUE(c) << c.error().message;
    EXPECT_EQ(c->baseline.k_theta_per_image, 0.01);
    EXPECT_EQ(c->baseline.k_rho_per_image, 0.01);
    EXPECT_EQ(c->baseline.search_half_width, 3);
    EXPECT_EQ(c->baseline.min_score, 0.1);
    EXPECT_EQ(c->baseline.rho_bar, 0.1);
    EXPECT_EQ(c->baseline.global_min_score, 0.5);
    EXPECT_EQ(c->baseline.lookahead_m, 0.39);  // data_matching_jackal.launch: 1.3 x 0.3 m
    EXPECT_EQ(c->baseline.goal_heading_tolerance_deg, 15.0);
    EXPECT_EQ(c->control.polar.max_v_mps, 0.35);
    EXPECT_EQ(c->control.polar.max_w_radps, 0.93);
    EXPECT_EQ(c->control.smc.max_v_mps, 0.4);
    EXPECT_EQ(c->control.smc.max_w_radps, 0.9425);
  }
}

TEST(Variants, NoVariantIsTheConfigItself) {
  Config base;
  base.repeat.g_theta = 7e-3;
  auto c = variant_config(base, RepeatMethod::odom, "");
  ASSERT_TRUE(c);
  EXPECT_EQ(dump_config(*c), dump_config(base));
}

TEST(Variants, UnknownVariantsNameTheMethodsOwn) {
  auto c = variant_config(Config{}, RepeatMethod::dallosto, "paper");
  ASSERT_FALSE(c);
  EXPECT_NE(c.error().message.find("published"), std::string::npos) << c.error().message;
  auto o = variant_config(Config{}, RepeatMethod::odom, "paper");
  ASSERT_FALSE(o);
  EXPECT_NE(o.error().message.find("none"), std::string::npos) << o.error().message;
  EXPECT_TRUE(method_variants(RepeatMethod::odom).empty());
}

TEST(Variants, MethodSpecsParseAndLabel) {
  auto a = parse_method_spec("event:paper");
  ASSERT_TRUE(a) << a.error().message;
  EXPECT_EQ(a->method, RepeatMethod::event);
  EXPECT_EQ(a->variant, "paper");
  EXPECT_EQ(a->label(), "event:paper");
  auto b = parse_method_spec("nourizadeh");
  ASSERT_TRUE(b);
  EXPECT_EQ(b->label(), "nourizadeh");
  EXPECT_FALSE(parse_method_spec("event:published"));
  EXPECT_FALSE(parse_method_spec("sonar"));
  EXPECT_FALSE(parse_method_spec("event:"));
}

}  // namespace
}  // namespace evtr::app
