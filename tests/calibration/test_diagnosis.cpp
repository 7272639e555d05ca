// Diagnosis: catalog, statistics, mechanisms in the virtual tests, synth
// hidden effects (fast tests).
#include <gtest/gtest.h>

#include <cstdio>

#include <cmath>

#include "bench_fixtures.hpp"
#include "demcal/calib/diagnosis.hpp"
#include "demcal/calib/input_error.hpp"
#include "demcal/calib/synth.hpp"

namespace demcal::calib {
namespace {

using test::Conditions;
using test::kSets;
using test::Measured;


TEST(MechanismCatalog, HasTheDesignIdsPerTest) {
  auto ids = [](BenchTest t) {
    std::vector<std::string> v;
    for (const Mechanism* m : MechanismsFor(t)) v.push_back(m->id);
    return v;
  };
  EXPECT_EQ(ids(BenchTest::kFreeFall),
            (std::vector<std::string>{"air_drag", "velocity_dependent_restitution", "restitution_power_law"}));
  EXPECT_EQ(ids(BenchTest::kInclinedPlane), (std::vector<std::string>{"load_dependent_friction", "tilt_rate_lag"}));
  EXPECT_EQ(ids(BenchTest::kLaunchRamp),
            (std::vector<std::string>{"air_drag", "viscous_rolling_resistance", "ramp_transition_loss"}));
  for (const Mechanism& m : MechanismCatalog()) {
    EXPECT_FALSE(m.physics.empty()) << m.id;
    EXPECT_FALSE(m.reference.empty()) << m.id;
  }
}

TEST(MechanismCatalog, WrongTestIsRejectedWithTheValidIds) {
  try {
    RequireMechanism("tilt_rate_lag", BenchTest::kFreeFall);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("air_drag"), std::string::npos) << e.what();
  }
}

TEST(MechanismCatalog, ApplyExtendsTheContactLawAndTheOptions) {
  ParameterSet s = LoadParameterSet(kSets + "measured.toml");
  VirtualTestOptions o;
  ApplyMechanisms(BenchTest::kFreeFall, {"air_drag", "velocity_dependent_restitution"}, {}, &s, &o);
  EXPECT_TRUE(o.air);
  EXPECT_EQ(s.contact.normal_model, "hertz_kuwabara_kono");
  ParameterSet r = LoadParameterSet(kSets + "measured.toml");
  VirtualTestOptions ro;
  ApplyMechanisms(BenchTest::kLaunchRamp, {"viscous_rolling_resistance", "ramp_transition_loss"},
                  {{"viscous_rolling_coefficient", 0.002}, {kMechRampTransitionLoss, 0.3}}, &r, &ro);
  EXPECT_EQ(r.contact.rolling_model, "B");
  EXPECT_DOUBLE_EQ(r.contact.viscous_rolling_coefficient, 0.002);
  EXPECT_DOUBLE_EQ(ro.mechanisms.at(kMechRampTransitionLoss), 0.3);
  EXPECT_DOUBLE_EQ(r.mechanisms.at("viscous_rolling_coefficient"), 0.002);  // travels with the set
  std::string err;
  EXPECT_TRUE(ro.IsValid(&err)) << err;
}

TEST(Statistics, DistributionTailsMatchTables) {
  EXPECT_NEAR(FDistributionSurvival(3.32, 2, 30), 0.05, 1e-3);
  EXPECT_NEAR(FDistributionSurvival(5.39, 2, 30), 0.01, 3e-4);
  EXPECT_NEAR(StudentTTwoSidedP(2.042, 30), 0.05, 1e-3);
  EXPECT_NEAR(StudentTTwoSidedP(0.0, 10), 1.0, 1e-12);
}

TEST(Statistics, TrendTestFindsACurveAndIgnoresNoise) {
  Dataset d;
  d.test = BenchTest::kFreeFall;
  d.has_measured = true;
  std::vector<double> flat, curved;
  for (int i = 0; i < 40; ++i) {
    FreeFallRow r;
    r.pair = Pair::kPw;
    r.drop_height_m = 0.05 + 0.95 * ((i * 7) % 40) / 39.0;
    r.rebound_height_m = 0.5 * r.drop_height_m;
    d.free_fall.push_back(r);
    const double noise = 0.02 * std::sin(12.9898 * i) * 1.7;  // deterministic, uncorrelated with H
    flat.push_back(noise);
    curved.push_back(noise + 0.25 * (r.drop_height_m - 0.5) * (r.drop_height_m - 0.5) - 0.02);
  }
  EXPECT_FALSE(TestResidualStructure(d, flat, 1, 0.01).structured);
  const ResidualStructure s = TestResidualStructure(d, curved, 1, 0.01);
  EXPECT_TRUE(s.structured);
  EXPECT_TRUE(s.trends.front().significant);
}

TEST(VirtualTestMechanisms, TiltLagAddsRateTimesReactionTime) {
  const ParameterSet s = LoadParameterSet(kSets + "measured.toml");
  VirtualTestOptions o;
  const double base = SimulateInclinedPlane(s, Pair::kPw, 4, 0.005, 4.0, Conditions(), o);
  o.mechanisms[kMechTiltReactionTime] = 0.25;
  EXPECT_NEAR(SimulateInclinedPlane(s, Pair::kPw, 4, 0.005, 4.0, Conditions(), o) - base, 1.0, 1e-9);
}

TEST(VirtualTestMechanisms, LoadDependentFrictionLowersTheAngleUnderLoad) {
  const ParameterSet s = LoadParameterSet(kSets + "measured.toml");
  VirtualTestOptions o;
  o.mechanisms[kMechLoadFrictionExponent] = 0.1;
  // At F_ref = 0.1 N (10.19 g) nothing changes; at 20 g friction is 2^-0.1 lower.
  const double at_ref = SimulateInclinedPlane(s, Pair::kPw, 4, 0.1 / 9.81 - 4 * 1.3822e-5, 2.0, Conditions(), o);
  const double base_ref = SimulateInclinedPlane(s, Pair::kPw, 4, 0.1 / 9.81 - 4 * 1.3822e-5, 2.0, Conditions(), {});
  EXPECT_NEAR(at_ref, base_ref, 0.02);
  const double heavy = SimulateInclinedPlane(s, Pair::kPw, 4, 0.02, 2.0, Conditions(), o);
  EXPECT_LT(heavy, base_ref - 0.5);
}

// The same law per contact in dem_core (contact_level_load_friction, the
// truth route of the seed tests): each of the four contacts carries about a
// quarter of the weight against F_ref / 4, so the onset is near the
// body-level law's. Equal loads would give the same angle exactly; on the
// tilted plate the downhill contacts carry more (for n = 0.1 and a ~20 %
// load transfer the total Coulomb capacity changes by ~0.1 %, about
// 0.03 deg), so 0.3 deg is a loose bound; the angle must still fall under
// load as the body-level one does (2^-0.1: about 1.3 deg at 20 g).
TEST(VirtualTestMechanisms, LoadDependentFrictionPerContactMatchesTheBodyLevelLaw) {
  const ParameterSet s = LoadParameterSet(kSets + "measured.toml");
  VirtualTestOptions body;
  body.mechanisms[kMechLoadFrictionExponent] = 0.1;
  VirtualTestOptions contact = body;
  contact.contact_level_load_friction = true;
  const double heavy_body = SimulateInclinedPlane(s, Pair::kPw, 4, 0.02, 2.0, Conditions(), body);
  const double heavy_contact = SimulateInclinedPlane(s, Pair::kPw, 4, 0.02, 2.0, Conditions(), contact);
  const double base = SimulateInclinedPlane(s, Pair::kPw, 4, 0.02, 2.0, Conditions(), {});
  EXPECT_NEAR(heavy_contact, heavy_body, 0.3);
  EXPECT_LT(heavy_contact, base - 0.5);
  std::printf("  20 g, n = 0.1: body-level %.3f deg, per contact %.3f deg, n = 0: %.3f deg\n", heavy_body,
              heavy_contact, base);
}

TEST(VirtualTestMechanisms, JointLossShortensTheRoll) {
  const ParameterSet s = LoadParameterSet(kSets + "measured.toml");
  VirtualTestOptions o;
  const double base = SimulateLaunchRamp(s, Pair::kPw, 40.0, 0.02, Conditions(), o);
  o.mechanisms[kMechRampTransitionLoss] = 0.5;  // loses 0.5 (1 - cos 40) = 11.7 % of the energy
  const double lossy = SimulateLaunchRamp(s, Pair::kPw, 40.0, 0.02, Conditions(), o);
  // Shorter, by about (but not exactly) the energy lost: the joint's own bounce changes with the speed.
  EXPECT_LT(lossy / base, 0.95);
  EXPECT_GT(lossy / base, 1 - 0.5 * (1 - std::cos(40.0 * dem::kPi / 180)) - 0.03);
}

TEST(SynthHiddenEffects, NamesParseAndWrongOnesAreRejected) {
  std::vector<std::string> ids;
  std::string err;
  EXPECT_TRUE(ParseHiddenEffect("air_drag+velocity_dependent_restitution", BenchTest::kFreeFall, &ids, &err));
  EXPECT_EQ(ids.size(), 2u);
  EXPECT_TRUE(ParseHiddenEffect("restitution_drift", BenchTest::kFreeFall, &ids, &err));
  EXPECT_FALSE(ParseHiddenEffect("tilt_rate_lag", BenchTest::kLaunchRamp, &ids, &err));
  EXPECT_NE(err.find("ramp_transition_loss"), std::string::npos) << err;
  SynthOptions o;
  o.test = BenchTest::kInclinedPlane;
  o.hidden_effect = "tilt_rate_lag";
  EXPECT_TRUE(o.IsValid(&err)) << err;
  o.hidden_effect = "air_drag";
  EXPECT_FALSE(o.IsValid(&err));
}

TEST(SynthHiddenEffects, HeaderRecordsTheEffectAndDriftFollowsTrialOrder) {
  const ParameterSet s = LoadParameterSet(kSets + "measured.toml");
  SynthOptions o;
  o.test = BenchTest::kFreeFall;
  o.trials = 6;
  o.pairs = {Pair::kPw};
  o.noise_rel = 0;
  o.hidden_effect = "restitution_drift";
  o.design_seed = 3;
  Dataset d = SynthesizeDataset(s, o, Conditions(), "test");
  bool found = false;
  for (const auto& c : d.comments) found = found || c.find("restitution_drift = 0.06") != std::string::npos;
  EXPECT_TRUE(found);
  // e x (1 -+ 0.03) at the first and last trial: h / (e^2 H) within 0.2 %.
  const double e = s.pw.restitution;
  const auto& first = d.free_fall.front();
  const auto& last = d.free_fall.back();
  EXPECT_NEAR(first.rebound_height_m / first.drop_height_m, std::pow(0.97 * e, 2), 0.003);
  EXPECT_NEAR(last.rebound_height_m / last.drop_height_m, std::pow(1.03 * e, 2), 0.003);
}

// The launch ramp's "ends" design (SynthOptions::RampHeights::kEnds): the
// same angles as the uniform design of the same design seed, each release at
// 5 mm or at the top (0.9 x ramp length x sin angle, at most 60 mm), and so a
// wider spread of launch speeds: the standard deviation of sqrt(h) (the
// speed's shape) at least 1.5x the uniform design's (about 1.8x expected).
TEST(SynthDesign, RampEndsReleasesAtFiveMillimetresOrTheTopWithTheSameAngles) {
  SynthOptions o;
  o.test = BenchTest::kLaunchRamp;
  o.trials = 200;
  o.pairs = {Pair::kPw};
  o.design_seed = 2025;
  const Dataset uniform = SynthesizeDesign(o, Conditions());
  o.ramp_heights = SynthOptions::RampHeights::kEnds;
  const Dataset ends = SynthesizeDesign(o, Conditions());
  ASSERT_EQ(ends.launch_ramp.size(), uniform.launch_ramp.size());
  auto sd_sqrt_h = [](const Dataset& d) {
    double s = 0, s2 = 0;
    for (const auto& r : d.launch_ramp) s += std::sqrt(r.release_height_m), s2 += r.release_height_m;
    const double n = double(d.launch_ramp.size());
    return std::sqrt(s2 / n - (s / n) * (s / n));
  };
  int low = 0;
  for (std::size_t i = 0; i < ends.launch_ramp.size(); ++i) {
    const auto& r = ends.launch_ramp[i];
    EXPECT_EQ(r.ramp_angle_deg, uniform.launch_ramp[i].ramp_angle_deg);
    const double top = std::min(0.060, 0.9 * 0.1 * std::sin(r.ramp_angle_deg * dem::kPi / 180));
    EXPECT_TRUE(r.release_height_m == 0.005 || std::abs(r.release_height_m - top) < 1e-12) << r.release_height_m;
    low += r.release_height_m == 0.005;
  }
  EXPECT_GT(low, 70);  // about half of 200 (binomial sd 7)
  EXPECT_LT(low, 130);
  EXPECT_GT(sd_sqrt_h(ends), 1.5 * sd_sqrt_h(uniform));
  std::string err;
  o.test = BenchTest::kFreeFall;  // a ramp design on another test is refused
  EXPECT_FALSE(o.IsValid(&err));
  EXPECT_NE(err.find("ramp_heights"), std::string::npos);
}

}  // namespace
}  // namespace demcal::calib
