// ParameterSet -> DemSystem: the one place where a calibration parameter set
// becomes DEM materials, pair coefficients and a contact law. The virtual
// bench tests use it and so will the spouted-bed driver, so that a fitted
// coefficient means the same thing in both.
//
// Materials: index 0 = the particle material ("particle": density and
// diameter of the particle given, Young's modulus and Poisson ratio from
// [contact]); index 1 = the wall material (ParameterSet::wall_material, e.g.
// "acrylic"; the same Young's modulus and Poisson ratio, density 1190 kg/m3,
// which no wall contact uses). Pairs: (particle, particle) <- [pp],
// (particle, wall) <- [pw]. A plate "of the particle material" (the ABS plate
// of the pp bench tests) is a wall with material index 0, so its contacts use
// the pp coefficients and the pp stiffness.
// Stiffness: contact.normal_stiffness_n_m if > 0, else from Young's modulus
// (LIGGGHTS hooke convention, see dem_core contact_law.hpp).
// Rolling model names of the parameter set map to dem_core as A -> kA,
// B -> kAB (A plus the viscous torque with viscous_rolling_coefficient),
// C -> kC.
#pragma once
#include <memory>

#include "demcal/calib/dataset.hpp"
#include "demcal/calib/parameter_set.hpp"
#include "demcal/dem/system.hpp"

namespace demcal::calib {

struct DemSceneOptions {
  double time_step_s = 0;            // required (> 0)
  double particle_diameter_m = 0;    // 0: the parameter set's particle
  double particle_density_kg_m3 = 0; // 0: the parameter set's particle
  dem::AmbientAir air;               // off by default
  dem::Vec3 gravity_m_s2 = dem::Vec3(0, 0, -9.81);
  double skin_m = 0;                 // Verlet-list skin; 0: dem_core's default (0.1 x the largest diameter)
  // Carry the set's contact-level mechanisms into every contact (e.g. the
  // spouted bed): load_dependent_friction becomes dem_core's load-dependent
  // Coulomb limit mu_0 (|F_n|/F_ref,c)^(-n), with the per-contact reference
  // load F_ref,c = F_ref / 4 (the bench's four-sphere body carries its weight
  // on four contacts). Off for the bench tests, which apply the mechanism to
  // the body as a whole.
  bool contact_level_mechanisms = false;
};

struct DemScene {
  std::unique_ptr<dem::DemSystem> system;
  int particle_material = 0;
  int wall_material = 1;
  double particle_radius_m = 0;
  double particle_density_kg_m3 = 0;
  // Material of a plate for the given pair: pp -> particle, pw -> wall.
  int PlateMaterial(Pair pair) const { return pair == Pair::kPp ? particle_material : wall_material; }
};

inline constexpr double kWallDensity_kg_m3 = 1190.0;  // acrylic (PMMA); unused by wall contacts

dem::ContactLawConfig ContactLawFromParameterSet(const ParameterSet& set);
dem::PairCoefficients DemPairCoefficients(const ParameterSet& set, Pair pair, bool contact_level_mechanisms = false);
// Builds an empty system (no particles, no walls) with the two materials and
// their pair coefficients. Throws dem::SetupError on invalid values.
DemScene MakeDemScene(const ParameterSet& set, const DemSceneOptions& options);

// Collision time (s) of one sphere of the scene's particle with a plate of
// the given pair at the given impact speed, contact mass `contact_mass_kg`
// (0: the sphere's mass). Used for the default time step.
double SphereOnPlateCollisionTime_s(const ParameterSet& set, Pair pair, double particle_diameter_m,
                                    double particle_density_kg_m3, double impact_speed_m_s,
                                    double contact_mass_kg = 0);

}  // namespace demcal::calib
