#include "demcal/calib/dem_setup.hpp"
#include "demcal/calib/virtual_tests.hpp"

#include <string>

namespace demcal::calib {

dem::ContactLawConfig ContactLawFromParameterSet(const ParameterSet& set) {
  dem::ContactLawConfig law;
  law.normal = dem::ParseNormalModel(set.contact.normal_model);
  const std::string& r = set.contact.rolling_model;
  if (r == "A") {
    law.rolling = dem::RollingModel::kA;
  } else if (r == "B") {
    law.rolling = dem::RollingModel::kAB;
  } else if (r == "C") {
    law.rolling = dem::RollingModel::kC;
  } else {
    throw dem::SetupError("contact.rolling_model = \"" + r + "\": must be one of A, B, C");
  }
  law.tangential_stiffness_ratio = set.contact.tangential_stiffness_ratio;
  law.characteristic_velocity_m_s = set.contact.characteristic_velocity_m_s;
  law.kk_reference_speed_m_s = set.contact.kk_reference_speed_m_s;
  return law;
}

dem::PairCoefficients DemPairCoefficients(const ParameterSet& set, Pair pair, bool contact_level_mechanisms) {
  const PairCoefficients& c = pair == Pair::kPp ? set.pp : set.pw;
  dem::PairCoefficients d;
  d.restitution = c.restitution;
  d.static_friction = c.static_friction;
  d.rolling_friction = c.rolling_friction;
  d.viscous_rolling_s_m = set.contact.viscous_rolling_coefficient;
  d.normal_stiffness_n_m = set.contact.normal_stiffness_n_m;
  if (contact_level_mechanisms) {
    const auto n = set.mechanisms.find(kMechLoadFrictionExponent);
    if (n != set.mechanisms.end() && n->second != 0.0) {
      const auto f = set.mechanisms.find(kMechLoadFrictionReferenceN);
      const double f_ref_body = (f != set.mechanisms.end() && f->second > 0) ? f->second : kDefaultLoadFrictionReferenceN;
      d.load_friction_exponent = n->second;
      d.load_friction_reference_n = f_ref_body / 4.0;  // four contacts of the bench body
    }
    // restitution_power_law: impact-speed dependent damping per contact.
    const auto a = set.mechanisms.find(kMechRestitutionExponent);
    if (a != set.mechanisms.end() && a->second != 0.0) {
      d.restitution_exponent = a->second;
      d.restitution_reference_speed_m_s = set.contact.kk_reference_speed_m_s;
    }
  }
  return d;
}

DemScene MakeDemScene(const ParameterSet& set, const DemSceneOptions& o) {
  dem::DemConfig cfg;
  cfg.time_step_s = o.time_step_s;
  cfg.gravity_m_s2 = o.gravity_m_s2;
  cfg.law = ContactLawFromParameterSet(set);
  cfg.air = o.air;
  cfg.skin_m = o.skin_m;
  DemScene s;
  s.system = std::make_unique<dem::DemSystem>(cfg);
  const double d = o.particle_diameter_m > 0 ? o.particle_diameter_m : set.particle.diameter_m;
  s.particle_density_kg_m3 = o.particle_density_kg_m3 > 0 ? o.particle_density_kg_m3 : set.particle.density_kg_m3;
  s.particle_radius_m = 0.5 * d;
  auto& mats = s.system->materials();
  s.particle_material =
      mats.Add({"particle", s.particle_density_kg_m3, set.contact.young_modulus_pa, set.contact.poisson_ratio});
  s.wall_material = mats.Add({set.wall_material.empty() ? std::string("wall") : set.wall_material,
                              kWallDensity_kg_m3, set.contact.young_modulus_pa, set.contact.poisson_ratio});
  mats.SetPair(s.particle_material, s.particle_material, DemPairCoefficients(set, Pair::kPp, o.contact_level_mechanisms));
  mats.SetPair(s.particle_material, s.wall_material, DemPairCoefficients(set, Pair::kPw, o.contact_level_mechanisms));
  return s;
}

double SphereOnPlateCollisionTime_s(const ParameterSet& set, Pair pair, double diameter_m, double density_kg_m3,
                                    double impact_speed_m_s, double contact_mass_kg) {
  DemSceneOptions o;
  o.time_step_s = 1e-9;  // probe only: never stepped
  o.particle_diameter_m = diameter_m;
  o.particle_density_kg_m3 = density_kg_m3;
  DemScene s = MakeDemScene(set, o);
  const double r = s.particle_radius_m;
  s.system->particles().AddSphere(dem::Vec3(0, 0, 1.0), r, s.particle_density_kg_m3, s.particle_material);
  s.system->AddWall(std::make_unique<dem::PlaneWall>(s.PlateMaterial(pair), dem::Vec3::Zero(), dem::Vec3::UnitZ()));
  s.system->Setup();
  const dem::PairConstants& pc = s.system->law().Pair(s.particle_material, s.PlateMaterial(pair));
  const double m = contact_mass_kg > 0 ? contact_mass_kg : s.system->particles().mass_kg[0];
  return s.system->law().CollisionTime_s(pc, r, m, impact_speed_m_s);
}

}  // namespace demcal::calib
