// The mechanism catalog: IDs as an enum that round-trips through its names,
// one row per enumerator in enum order, and each row's apply hook changing
// the set and the test options as mechanisms.hpp documents it.
#include <gtest/gtest.h>

#include <string>

#include "demcal/calib/input_error.hpp"
#include "demcal/calib/mechanisms.hpp"

namespace demcal::calib {
namespace {

TEST(MechanismCatalog, EveryIdRoundTripsThroughItsNameInEnumOrder) {
  const std::vector<Mechanism>& catalog = MechanismCatalog();
  ASSERT_EQ(catalog.size(), 7u);  // the seven mechanisms of docs/diagnosis.md
  for (std::size_t i = 0; i < catalog.size(); ++i) {
    const Mechanism& m = catalog[i];
    EXPECT_EQ(static_cast<std::size_t>(m.kind), i) << m.id;
    EXPECT_EQ(m.id, ToString(m.kind));
    ASSERT_TRUE(TryParseMechanismId(m.id).has_value()) << m.id;
    EXPECT_EQ(*TryParseMechanismId(m.id), m.kind);
    EXPECT_NE(m.apply, nullptr) << m.id;
  }
  EXPECT_FALSE(TryParseMechanismId("air_drag_").has_value());
}

TEST(MechanismCatalog, OnlyTheParameterFreeMechanismsAreDemVariants) {
  for (const Mechanism& m : MechanismCatalog()) EXPECT_EQ(m.dem_variant, m.parameters.empty()) << m.id;
}

TEST(MechanismCatalog, ApplyHooksChangeTheSetAndOptionsAsDocumented) {
  ParameterSet set;
  set.contact.normal_model = "linear";
  set.contact.rolling_model = "A";
  VirtualTestOptions o;
  ApplyMechanisms(BenchTest::kFreeFall, {"air_drag", "velocity_dependent_restitution"}, {}, &set, &o);
  EXPECT_TRUE(o.air);
  EXPECT_EQ(o.air_drag_multiplier, 1.0);  // no hidden multiplier given
  EXPECT_EQ(set.contact.normal_model, "hertz_kuwabara_kono");

  ParameterSet ramp_set;
  VirtualTestOptions ro;
  ApplyMechanisms(BenchTest::kLaunchRamp, {"viscous_rolling_resistance", "ramp_transition_loss"},
                  {{"viscous_rolling_coefficient", -0.5}, {kMechRampTransitionLoss, 0.3}}, &ramp_set, &ro);
  EXPECT_EQ(ramp_set.contact.rolling_model, "B");
  EXPECT_EQ(ramp_set.contact.viscous_rolling_coefficient, 0.0);  // a viscous coefficient is never negative
  EXPECT_EQ(ro.mechanisms.at(kMechRampTransitionLoss), 0.3);
  EXPECT_EQ(ramp_set.mechanisms.at(kMechRampTransitionLoss), 0.3);

  ParameterSet plane_set;
  VirtualTestOptions po;
  ApplyMechanisms(BenchTest::kInclinedPlane, {"tilt_rate_lag"}, {}, &plane_set, &po);
  EXPECT_EQ(po.mechanisms.at(kMechTiltReactionTime), 0.05);  // the catalog's start value
}

TEST(MechanismCatalog, AMechanismOfAnotherTestIsRefusedNamingTheValidOnes) {
  ParameterSet set;
  VirtualTestOptions o;
  try {
    ApplyMechanisms(BenchTest::kInclinedPlane, {"air_drag"}, {}, &set, &o);
    FAIL() << "no error";
  } catch (const InputError& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("load_dependent_friction, tilt_rate_lag"), std::string::npos) << msg;
  }
}

}  // namespace
}  // namespace demcal::calib
