// Virtual bench tests against the physics they must reproduce: rebound near
// e^2 H, slide onset near atan(mu_s), rolling distance near h / mu_r.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>

#include "bench_fixtures.hpp"
#include "demcal/calib/dem_setup.hpp"
#include "demcal/calib/parameter_set.hpp"
#include "demcal/calib/virtual_tests.hpp"

namespace demcal::calib {
namespace {

using test::Conditions;
using test::kSets;
using test::Measured;



TEST(VirtualTestOptions, DefaultOptionsAreValid) {
  std::string err;
  EXPECT_TRUE(VirtualTestOptions{}.IsValid(&err)) << err;
  VirtualTestOptions o;
  o.slide_threshold_m = -1;
  EXPECT_FALSE(o.IsValid(&err));
  EXPECT_NE(err.find("slide_threshold_m"), std::string::npos);
}

TEST(VirtualTestOptions, UnknownMechanismIsRejected) {
  VirtualTestOptions o;
  o.mechanisms["tilt_reaction_tme_s"] = 0.1;
  EXPECT_THROW(SimulateFreeFall(Measured(), Pair::kPp, 0.1, Conditions(), o), dem::SetupError);
}

TEST(DemSetup, PairsUseTheSetsCoefficientsAndStiffness) {
  ParameterSet s = Measured();
  s.contact.normal_stiffness_n_m = 2000.0;
  DemSceneOptions o;
  o.time_step_s = 1e-6;
  DemScene sc = MakeDemScene(s, o);
  const auto& m = sc.system->materials();
  EXPECT_DOUBLE_EQ(m.Pair(0, 0).restitution, s.pp.restitution);
  EXPECT_DOUBLE_EQ(m.Pair(0, 1).static_friction, s.pw.static_friction);
  EXPECT_DOUBLE_EQ(m.Pair(0, 1).normal_stiffness_n_m, 2000.0);
  EXPECT_EQ(m[1].name, "acrylic");
}

TEST(FreeFall, ReboundIsNearESquaredTimesDropHeight) {
  const ParameterSet s = Measured();
  for (Pair pair : {Pair::kPp, Pair::kPw}) {
    const double e = pair == Pair::kPp ? s.pp.restitution : s.pw.restitution;
    for (double h : {0.05, 0.5}) {
      const double apex = SimulateFreeFall(s, pair, h, Conditions());
      // Linear law: e exact for the contact; gravity during the soft contact
      // (K ~ 1e3 N/m) raises the apex a little: ~1.5 % at 5 cm, < 1 % at 0.5 m.
      const double tol = h < 0.1 ? 0.02 : 0.01;
      EXPECT_NEAR(apex, e * e * h, tol * e * e * h) << ToString(pair) << " H = " << h;
    }
  }
}

TEST(FreeFall, AirDragLowersTheRebound) {
  const ParameterSet s = Measured();
  VirtualTestOptions air;
  air.air = true;
  const double without = SimulateFreeFall(s, Pair::kPw, 1.0, Conditions());
  const double with = SimulateFreeFall(s, Pair::kPw, 1.0, Conditions(), air);
  EXPECT_LT(with, 0.97 * without);
  EXPECT_GT(with, 0.7 * without);
}

TEST(FreeFall, NoReboundIsAFailureNotACrash) {
  ParameterSet s = Measured();
  s.pw.restitution = 0.01;
  VirtualTestOptions o;
  o.max_extra_time_s = 0.05;
  // Tiny restitution: the apex is tiny but the test still returns or throws VirtualTestError.
  try {
    const double apex = SimulateFreeFall(s, Pair::kPw, 0.05, Conditions(), o);
    EXPECT_LT(apex, 1e-4);
  } catch (const VirtualTestError&) {
  }
}

TEST(InclinedPlane, SlideOnsetIsNearAtanStaticFriction) {
  const ParameterSet s = Measured();
  for (Pair pair : {Pair::kPp, Pair::kPw}) {
    const double mu = pair == Pair::kPp ? s.pp.static_friction : s.pw.static_friction;
    const double theta = SimulateInclinedPlane(s, pair, 4, 0.0, 2.0, Conditions());
    const double expected = std::atan(mu) * 180.0 / dem::kPi;
    // Onset lags atan(mu_s) by the time the body needs to move 0.5 mm.
    EXPECT_GT(theta, expected);
    EXPECT_LT(theta, expected + 1.0) << ToString(pair);
  }
}

TEST(InclinedPlane, PretiltedStartMatchesStartFromHorizontal) {
  const ParameterSet s = Measured();
  VirtualTestOptions horizontal;
  horizontal.pretilt_margin_deg = 90.0;
  const double fast = SimulateInclinedPlane(s, Pair::kPw, 4, 0.01, 5.0, Conditions());
  const double full = SimulateInclinedPlane(s, Pair::kPw, 4, 0.01, 5.0, Conditions(), horizontal);
  EXPECT_NEAR(fast, full, 0.05);
}

TEST(InclinedPlane, TooFewSpheresIsASetupError) {
  EXPECT_THROW(SimulateInclinedPlane(Measured(), Pair::kPw, 2, 0.0, 1.0, Conditions()), dem::SetupError);
}

TEST(LaunchRamp, RollingDistanceIsNearReleaseHeightOverRollingFriction) {
  const ParameterSet s = Measured();
  for (Pair pair : {Pair::kPp, Pair::kPw}) {
    const double mu_r = pair == Pair::kPp ? s.pp.rolling_friction : s.pw.rolling_friction;
    const double h = 0.01;
    // Flat track, shallow ramp: the closed form holds to within the ramp-side
    // rolling loss (h / tan(theta) on the incline... ~ mu_r / tan(theta)) and the kink.
    const double d = SimulateLaunchRamp(s, pair, 10.0, h, Conditions(90.0));
    EXPECT_NEAR(d, h / mu_r, 0.15 * h / mu_r) << ToString(pair);
    EXPECT_LT(d, h / mu_r) << ToString(pair);
  }
}

TEST(LaunchRamp, SteepRampLosesMoreAtTheKink) {
  const ParameterSet s = Measured();
  const double shallow = SimulateLaunchRamp(s, Pair::kPw, 10.0, 0.01, Conditions());
  const double steep = SimulateLaunchRamp(s, Pair::kPw, 40.0, 0.01, Conditions());
  EXPECT_LT(steep, shallow);
}

}  // namespace
}  // namespace demcal::calib
