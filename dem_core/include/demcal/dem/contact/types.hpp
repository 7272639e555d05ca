// The types every contact sub-model sees: the model identifiers, the law's
// configuration, the per-pair constants, the contact's history and
// kinematics, and what a force pass returns. The sub-models themselves are
// one file each beside this one (normal_*.hpp, rolling_*.hpp); registry.hpp
// lists them (docs/code_map.md: how to add one).
//
// Sign conventions: n is the unit vector from body i's centre towards body j
// (or towards the wall); overlap delta > 0; v_rel is the velocity of i's
// contact point minus j's; v_n = v_rel . n > 0 while approaching.
#pragma once
#include <string>
#include <string_view>

#include "demcal/dem/materials.hpp"
#include "demcal/dem/types.hpp"

namespace demcal::dem {

// Normal force laws (one file each: normal_linear.hpp, normal_hertz_tsuji.hpp,
// normal_hertz_kuwabara_kono.hpp). The enumerator is the law's identifier in
// configurations and checkpoints; registry.hpp maps it to the sub-model.
enum class NormalModel { kLinear, kHertzTsuji, kHertzKuwabaraKono };

// Rolling resistance, named as in Ai, Chen, Rotter & Ooi, Powder Technol. 206
// (2011) 269 (one file each: rolling_none.hpp, rolling_a.hpp, rolling_b.hpp,
// rolling_c.hpp, rolling_ab.hpp).
enum class RollingModel { kNone, kA, kB, kC, kAB };

// What a sub-model needs from the pair coefficients and materials.
struct CoefficientSpec {
  std::string name;
  std::string unit;
  std::string rule;
};

struct ContactLawConfig {
  NormalModel normal = NormalModel::kLinear;
  RollingModel rolling = RollingModel::kA;
  double tangential_stiffness_ratio = 2.0 / 7.0;  // k_t / k_n
  double tangential_damping_ratio = 1.0;         // gamma_t / gamma_n
  double epsd_damping_ratio = 0.3;               // eta_r of model C (Ai et al. 2011)
  double characteristic_velocity_m_s = 2.0;      // K from Young's modulus (LIGGGHTS hooke)
  double kk_reference_speed_m_s = 1.0;           // Kuwabara-Kono: e holds at this impact speed
};

// Per-pair constants derived once at setup (no runtime model lookups in the
// hot loop beyond one dispatch per force pass).
struct PairConstants {
  double mu_s = 0, mu_r = 0, mu_v_s_m = 0;
  double k_linear_n_m = 0;     // linear: K
  double beta = 0;             // linear: -ln e / sqrt(pi^2 + ln^2 e)
  double y_eff_pa = 0;         // Hertz: Y* = 1 / ((1-nu_i^2)/Y_i + (1-nu_j^2)/Y_j)
  double tsuji_alpha = 0;      // Hertz-Tsuji damping constant alpha(e)
  double kk_dissipative_time_s = 0;  // Kuwabara-Kono A
  double restitution = 1;
  double load_n = 0;        // load-dependent friction exponent n (0: Coulomb with constant mu_s)
  double load_scale = 0;    // mu_s F_ref^n, so that the limit is load_scale |F_n|^(1-n)
  double ref_r_eff_m = 0;   // reference geometry of the pair (time-step checks)
  double ref_m_eff_kg = 0;
  double restitution_exponent = 0, restitution_reference_speed_m_s = 1;  // impact_restitution.hpp (linear law)
};

struct ContactHistory {
  Vec3 tangential_spring_m = Vec3::Zero();  // Cundall-Strack elastic tangential displacement
  Vec3 rolling_torque_n_m = Vec3::Zero();   // model C spring torque
  double impact_beta = -1;                  // impact_restitution.hpp: this contact's beta (< 0: not yet set)
  // True when the contact carries anything a new contact must not inherit:
  // a spring, a rolling torque, or the damping fixed at its first step (a
  // head-on bounce leaves both springs at zero and only the latter set).
  // with_impact_damping false skips the last test where no pair has a
  // restitution exponent (ContactLaw::any_impact_restitution; the wall
  // reset runs it for every untouched facet of a near-wall particle).
  bool Holds(bool with_impact_damping = true) const {
    return tangential_spring_m.squaredNorm() != 0.0 || rolling_torque_n_m.squaredNorm() != 0.0 ||
           (with_impact_damping && impact_beta >= 0.0);
  }
};

struct ContactKinematics {
  Vec3 n;                 // unit, i -> j
  double overlap_m;       // > 0
  double r_eff_m;         // R*
  double m_eff_kg;        // m*
  double arm_i_m, arm_j_m;  // centre-to-contact-point distances
  double inertia_roll_kg_m2;  // I_r for rolling clipping and model C damping
  Vec3 v_rel_m_s;         // contact-point velocity of i minus j
  Vec3 omega_rel_rad_s;   // omega_i - omega_j
};

struct ContactResult {
  Vec3 force_on_i_n;
  Vec3 torque_on_i_n_m;
  Vec3 torque_on_j_n_m;
  double normal_force_n;   // signed F_n (positive repulsive)
  bool sliding;
};

// The normal sub-model's share of a contact: the signed normal force, the
// stiffness the tangential spring scales with, and the normal damping
// coefficient the tangential damping scales with.
struct NormalForce {
  double f_n_n;        // positive repulsive
  double k_tan_n_m;    // tangential spring: k_t = tangential_stiffness_ratio x this
  double gamma_n_n_s_m;  // normal damping coefficient (tangential: tangential_damping_ratio x this)
};

// What a normal sub-model's Setup reads for one material pair (walls: the
// wall side has infinite radius and mass, so r_eff = R_i, m_eff = m_i).
struct PairSetupInput {
  const std::string& pair_name;  // e.g. "glass-acrylic", for error messages
  const PairCoefficients& coefficients;
  double r_eff_m, m_eff_kg;
};

// The rolling sub-model's inputs beyond the kinematics.
struct RollingInput {
  Vec3 w_r;            // relative rolling velocity: omega_rel minus its component along n
  double w_mag;        // |w_r|
  double lever_m;      // rolling radius R_r = R*
  double f_pos_n;      // max(F_n, 0)
  double k_tan_n_m;    // the normal sub-model's tangential stiffness scale (model C's k_r)
};

}  // namespace demcal::dem
