// A mechanism found by the diagnosis reaches every later simulation: with
// contact_level_mechanisms, the set's load_dependent_friction becomes
// dem_core's load-dependent Coulomb limit in each contact.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>

#include "demcal/calib/dem_setup.hpp"
#include "demcal/calib/parameter_set.hpp"
#include "demcal/calib/virtual_tests.hpp"

namespace demcal::calib {
namespace {

ParameterSet SetWithLoadDependentFriction() {
  ParameterSet s = LoadParameterSet(std::string(DEMCAL_SOURCE_DIR) + "/experiments_data/parameter_sets/measured.toml");
  s.mechanisms[kMechLoadFrictionExponent] = 0.2;
  s.mechanisms[kMechLoadFrictionReferenceN] = 0.1;
  return s;
}

double SetUpAndReadLoadExponent(const ParameterSet& set, bool contact_level) {
  DemSceneOptions o;
  o.time_step_s = 1e-6;
  o.contact_level_mechanisms = contact_level;
  DemScene scene = MakeDemScene(set, o);
  scene.system->particles().AddSphere(dem::Vec3::Zero(), scene.particle_radius_m, scene.particle_density_kg_m3,
                                      scene.particle_material);
  scene.system->Setup();
  const dem::PairConstants& pc = scene.system->law().Pair(scene.particle_material, scene.particle_material);
  // The limit is load_scale |F_n|^(1-n) = mu_0 F_ref,c^n |F_n|^(1-n), F_ref,c = 0.1 N / 4.
  if (pc.load_n > 0) EXPECT_NEAR(pc.load_scale, set.pp.static_friction * std::pow(0.025, 0.2), 1e-12);
  return pc.load_n;
}

TEST(ContactLevelMechanisms, LoadDependentFrictionReachesEveryContactWhenAsked) {
  const ParameterSet set = SetWithLoadDependentFriction();
  EXPECT_DOUBLE_EQ(SetUpAndReadLoadExponent(set, true), 0.2);
  EXPECT_DOUBLE_EQ(SetUpAndReadLoadExponent(set, false), 0.0) << "bench tests apply it to the body, not per contact";
}

// restitution_power_law at contact level: a sphere meeting a plate at speed
// v rebounds with 1 - e(v) = (1 - e_ref) (v / v_ref)^alpha (alpha = 0.3,
// e_ref = 0.8 at 1 m/s). Gravity off and a stiff contact, so the rebound
// speed ratio is the contact's restitution: tolerance 0.3 % (the damping is
// set from the first step's approach speed, which gravity-free is v).
double ReboundRatio(const ParameterSet& set, double v) {
  DemSceneOptions o;
  o.time_step_s = 2e-6;
  o.gravity_m_s2 = dem::Vec3::Zero();
  o.contact_level_mechanisms = true;
  DemScene sc = MakeDemScene(set, o);
  dem::DemSystem& sys = *sc.system;
  sys.AddWall(std::make_unique<dem::PlaneWall>(sc.PlateMaterial(Pair::kPw), dem::Vec3::Zero(), dem::Vec3::UnitZ(), "plate"));
  const double r = sc.particle_radius_m;
  auto& p = sys.particles();
  p.AddSphere(dem::Vec3(0, 0, r + 2e-6 * v), r, sc.particle_density_kg_m3, sc.particle_material);
  p.velocity_m_s[0] = dem::Vec3(0, 0, -v);
  sys.Setup();
  for (int k = 0; k < 200000; ++k) {
    sys.Step();
    if (p.position_m[0].z() > r + 1e-4 && p.velocity_m_s[0].z() > 0) return p.velocity_m_s[0].z() / v;
  }
  return NAN;
}

TEST(ContactLevelMechanisms, FreeShapeRestitutionSetsEachContactsDampingFromItsImpactSpeed) {
  ParameterSet set = LoadParameterSet(std::string(DEMCAL_SOURCE_DIR) + "/experiments_data/parameter_sets/measured.toml");
  set.pw.restitution = 0.8;
  set.contact.normal_stiffness_n_m = 2e3;  // 2.93 mm sphere: t_c about 0.1 ms, 50 steps
  set.contact.kk_reference_speed_m_s = 1.0;
  set.mechanisms[kMechRestitutionExponent] = 0.3;
  for (double v : {0.5, 1.0, 2.0, 4.0}) {
    const double expected = 1 - 0.2 * std::pow(v, 0.3);
    EXPECT_NEAR(ReboundRatio(set, v), expected, 0.003 * expected) << "impact speed " << v << " m/s";
  }
  set.mechanisms.erase(kMechRestitutionExponent);  // without it: constant e
  EXPECT_NEAR(ReboundRatio(set, 4.0), 0.8, 0.003 * 0.8);
}

}  // namespace
}  // namespace demcal::calib
